//! Evaluation on a dataset of our own, end to end at the library level: a procedural dataset,
//! an evaluator trained on it for a few steps (saved and reloaded), and `run_evaluation` with
//! stand-in generators — one that replays the real clips, one that freezes a single pose.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use semboost_eval::data::{
    train_evaluator_on_dataset, DatasetEvaluator, DatasetTrainingOptions, EvalSet, EvalSetOptions,
    WordFeatureSpec,
};
use semboost_eval::evaluator::EvaluatorTrainingConfig;
use semboost_eval::report::{
    run_evaluation, EvalReport, EvalRunOptions, ModelUnderTest, MotionGenerator, ReportSettings,
};
use semboost_eval::EvalError;
use semboost_motion::dataset::Split;
use semboost_motion::features::Features;
use semboost_synth::{write_dataset, SynthConfig};

/// Clips for a test split of ≥ 32 samples.
const CLIPS: usize = 300;

/// Replays the first real clip whose caption is the prompt, from its first frame.
struct Replay<'a>(&'a EvalSet);

impl MotionGenerator for Replay<'_> {
    fn max_frames(&self) -> usize {
        100
    }
    fn feature_dim(&self) -> usize {
        263
    }
    fn generate(
        &self,
        prompts: &[&str],
        lengths: &[usize],
        _: u64,
    ) -> Result<Vec<Features>, EvalError> {
        Ok(prompts
            .iter()
            .zip(lengths)
            .map(|(p, &len)| {
                let clip = self
                    .0
                    .clips
                    .iter()
                    .find(|c| c.captions.iter().any(|cap| cap.text == *p))
                    .expect("prompt from the set");
                Features {
                    dim: 263,
                    data: clip.features.data[..len * 263].to_vec(),
                }
            })
            .collect())
    }
}

/// Every motion is the first frame of the first clip, held (`dim` features wide).
struct Frozen<'a>(&'a EvalSet, usize);

impl MotionGenerator for Frozen<'_> {
    fn max_frames(&self) -> usize {
        100
    }
    fn feature_dim(&self) -> usize {
        self.1
    }
    fn generate(
        &self,
        prompts: &[&str],
        lengths: &[usize],
        _: u64,
    ) -> Result<Vec<Features>, EvalError> {
        let first = &self.0.clips[0].features.data[..263];
        let mut row = first.to_vec();
        row.resize(self.1, 0.0);
        // Root velocities zero: the pose stays in place.
        row[1..3].fill(0.0);
        Ok(prompts
            .iter()
            .zip(lengths)
            .map(|(_, &len)| Features {
                dim: self.1,
                data: row.repeat(len),
            })
            .collect())
    }
}

fn dataset(dir: &Path) {
    let config = SynthConfig {
        clips: CLIPS,
        seed: 2,
        threads: 0,
    };
    write_dataset(dir, &config, &|_| {}, &AtomicBool::new(false)).unwrap();
}

fn tiny_evaluator(dir: &Path) -> DatasetEvaluator {
    let device = semboost_model::test_device();
    let sizes = EvaluatorTrainingConfig::new(0, 0)
        .with_movement_hidden(16)
        .with_movement_latent(16)
        .with_text_hidden(16)
        .with_motion_hidden(16)
        .with_coemb(16);
    let options = DatasetTrainingOptions {
        steps: 2,
        batch_size: 8,
        max_motion_length: 100,
        ..DatasetTrainingOptions::default()
    };
    let mut seen = Vec::new();
    let trained = train_evaluator_on_dataset(
        dir,
        sizes,
        WordFeatureSpec::Hashed { dim: 8, seed: 0 },
        &options,
        &device.clone().autodiff(),
        &mut |s| {
            seen.push(s.step);
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert_eq!(seen, vec![1, 2]);
    assert_eq!(trained.evaluator.pose_dim(), 263);
    assert!(trained.final_loss.is_finite());
    let saved = dir.join("evaluator");
    trained.evaluator.save(&saved).unwrap();
    // Saving again replaces the directory in place.
    trained.evaluator.save(&saved).unwrap();
    DatasetEvaluator::load(&saved, &device).unwrap()
}

fn run(
    set: &EvalSet,
    evaluator: &DatasetEvaluator,
    gens: &[(&str, &dyn MotionGenerator)],
) -> Result<EvalReport, EvalError> {
    let models: Vec<ModelUnderTest<'_>> = gens
        .iter()
        .map(|(name, g)| ModelUnderTest {
            name: name.to_string(),
            generator: *g,
            enhanced_prompts: false,
            arch: None,
            captions: None,
        })
        .collect();
    let options = EvalRunOptions {
        replications: 2,
        diversity_times: 10,
        ..EvalRunOptions::default()
    };
    run_evaluation(
        set,
        evaluator,
        &models,
        &options,
        ReportSettings::default(),
        &mut |_| ControlFlow::Continue(()),
    )
}

#[test]
fn replayed_real_motion_beats_a_frozen_pose_and_bad_inputs_are_typed() {
    let tmp = tempfile::tempdir().unwrap();
    dataset(tmp.path());
    let evaluator = tiny_evaluator(tmp.path());
    let set = EvalSet::load(tmp.path(), Split::Test, &EvalSetOptions::default()).unwrap();
    assert!(set.clips.len() >= 32, "{} test samples", set.clips.len());

    let replay = Replay(&set);
    let frozen = Frozen(&set, 263);
    let frozen_269 = Frozen(&set, 269);
    let rows: [(&str, &dyn MotionGenerator); 3] = [
        ("replay", &replay),
        ("frozen", &frozen),
        ("frozen269", &frozen_269),
    ];
    let report = run(&set, &evaluator, &rows).unwrap();
    let [replay_row, frozen_row, frozen269_row] = &report.models[..] else {
        panic!("three rows");
    };
    assert!(report.real.fid.mean < frozen_row.fid.mean, "{report:#?}");
    assert!(replay_row.fid.mean < frozen_row.fid.mean, "{report:#?}");
    assert!(replay_row.ts.mean > frozen_row.ts.mean, "{report:#?}");
    // A held pose has (almost) no spread. (R-precision is not compared: the tiny evaluator
    // trained for two steps ranks captions near chance for both, so the order is a coin flip.)
    assert!(
        replay_row.diversity.mean > 2.0 * frozen_row.diversity.mean,
        "{report:#?}"
    );
    for row in std::iter::once(&report.real).chain(&report.models) {
        let [top1, top2, top3] = row.r_precision.map(|r| r.mean);
        assert!(
            (0.0..=1.0).contains(&top1) && top1 <= top2 && top2 <= top3 && top3 <= 1.0,
            "R-precision must be non-decreasing in k: {:?}",
            row.r_precision
        );
    }
    // 269 features reach the 263-feature evaluator (re-derived from their joints): the same
    // held pose, so the same kind of row as the 263 one (finite, far from the real motions).
    assert!(frozen269_row.fid.mean.is_finite());
    assert!(frozen269_row.fid.mean > report.real.fid.mean, "{report:#?}");
    assert_eq!(report.settings.replications, 2);
    assert_eq!(report.settings.window, 100);
    // Seeded replications: the same run gives the same report, value for value.
    assert_eq!(run(&set, &evaluator, &rows).unwrap(), report);

    let odd = Frozen(&set, 100);
    let err = run(&set, &evaluator, &[("odd", &odd)]).unwrap_err();
    assert!(
        matches!(
            err,
            EvalError::DimMismatch {
                got: 100,
                expected: 263,
                ..
            }
        ),
        "{err}"
    );

    let mut small = set.clone();
    small.clips.truncate(31);
    let err = run(&small, &evaluator, &[]).unwrap_err();
    assert!(
        matches!(
            err,
            EvalError::TooFewClips {
                have: 31,
                need: 32,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn missing_evaluator_files_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let device = semboost_model::test_device();
    let err = DatasetEvaluator::load(&tmp.path().join("none"), &device).unwrap_err();
    assert!(err.to_string().contains("none"), "{err}");
    std::fs::create_dir(tmp.path().join("empty")).unwrap();
    let err = DatasetEvaluator::load(&tmp.path().join("empty"), &device).unwrap_err();
    assert!(err.to_string().contains("evaluator.json"), "{err}");
}
