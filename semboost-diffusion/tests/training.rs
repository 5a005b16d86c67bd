//! Training loop: the loss drops, a resumed run repeats the uninterrupted one exactly, NaN stops
//! with the step number.

mod common;

use std::ops::ControlFlow;

use burn::tensor::{Bool, Device, Tensor, TensorData};
use common::{ToyDenoiser, ToyDenoiserConfig, TEXT_DIM, WORDS};
use semboost_diffusion::train::trainer::{write_dir_atomically, STATE_FILE};
use semboost_diffusion::train::AllReduce;
use semboost_diffusion::{
    BatchSource, BetaSchedule, DiffusionBatch, DiffusionError, EmaConfig, LrScheduleConfig,
    NoiseSchedule, OptimizerConfig, SeededRng, TrainConfig, Trainer,
};
use semboost_model::TextCondition;

const FEATURES: usize = 5;
const FRAMES: usize = 6;
const CLIPS: usize = 8;

/// Clip i is a constant motion x0 = M·s_i determined by its sentence s_i, so a model that reads
/// the text can drive the x0 loss towards 0. Lengths vary so the mask matters.
struct ToyData {
    poison: bool,
}

fn sentence(i: usize) -> Vec<f32> {
    (0..TEXT_DIM)
        .map(|k| (((i * 3 + k * 5) % 7) as f32 - 3.0) / 3.0)
        .collect()
}

fn motion_row(i: usize) -> Vec<f32> {
    let s = sentence(i);
    (0..FEATURES)
        .map(|f| {
            (0..TEXT_DIM)
                .map(|k| s[k] * (((f + 2 * k) % 3) as f32 - 1.0))
                .sum()
        })
        .collect()
}

impl BatchSource<ToyDenoiser> for ToyData {
    type Condition = TextCondition;

    fn len(&self) -> usize {
        CLIPS
    }

    fn batch(
        &mut self,
        indices: &[usize],
        rng: &mut SeededRng,
        device: &Device,
    ) -> semboost_diffusion::Result<(DiffusionBatch, TextCondition)> {
        let b = indices.len();
        let mut motion = Vec::new();
        let mut mask = Vec::new();
        // A random crop length, drawn from the trainer's stream like a real loader would.
        let extra: usize = rand::Rng::random_range(rng.rng(), 0..2);
        for &i in indices {
            let length = FRAMES - (i % 3) + extra - 1;
            for frame in 0..FRAMES {
                let valid = frame < length.min(FRAMES);
                mask.push(valid);
                let row = motion_row(i);
                motion.extend(row.iter().map(|v| if valid { *v } else { 0.0 }));
            }
        }
        if self.poison {
            motion[0] = f32::NAN;
        }
        let sentences: Vec<f32> = indices.iter().flat_map(|i| sentence(*i)).collect();
        let text = TextCondition {
            sentence: Tensor::from_data(TensorData::new(sentences, [b, TEXT_DIM]), device),
            words: Tensor::zeros([b, WORDS, TEXT_DIM], device),
            word_mask: Tensor::<2, Bool>::from_data(
                TensorData::new(vec![true; b * WORDS], [b, WORDS]),
                device,
            ),
        };
        let batch = DiffusionBatch {
            motion: Tensor::from_data(TensorData::new(motion, [b, FRAMES, FEATURES]), device),
            frame_mask: Tensor::from_data(TensorData::new(mask, [b, FRAMES]), device),
        };
        Ok((batch, text))
    }
}

fn config(max_steps: u64, ema: bool) -> TrainConfig {
    TrainConfig {
        lr: LrScheduleConfig {
            lr: 2e-2,
            min_lr: 1e-3,
            warmup_steps: 5,
            cycle_steps: 100,
        },
        optimizer: OptimizerConfig {
            weight_decay: 1e-4,
            grad_clip_norm: Some(1.0),
            ..OptimizerConfig::default()
        },
        cond_drop_prob: 0.1,
        ema: ema.then_some(EmaConfig {
            decay: 0.9,
            warmup: true,
        }),
        batch_size: 4,
        max_steps,
        seed: 17,
        lambda_vel: 0.0,
        devices: Vec::new(),
    }
}

/// The starting weights of the tests here, the same in every process: they compare runs number
/// by number. Drawing from burn's process-wide stream instead, seeded from entropy, made the
/// 1-vs-2-rank test fail about one run in twenty (seen in CI before 62b32e9): its worst weight depends on
/// where training starts. Over seeds 0..60 its largest relative difference had a median of 5e-7
/// and a maximum of 9.3e-6 (a weight of 2.8e-4, where the 1e-3 floor of
/// [`max_relative_difference`] turns an absolute 9e-9 into that).
fn toy_model() -> ToyDenoiser {
    seeded_toy_model(17)
}

fn seeded_toy_model(seed: u64) -> ToyDenoiser {
    ToyDenoiserConfig::new(FEATURES)
        .with_max_frames(FRAMES)
        .with_steps(100)
        .init_seeded(seed, &semboost_model::test_device().autodiff())
}

fn trainer(max_steps: u64, ema: bool) -> Trainer<ToyDenoiser> {
    trainer_from(toy_model(), max_steps, ema)
}

fn trainer_from(model: ToyDenoiser, max_steps: u64, ema: bool) -> Trainer<ToyDenoiser> {
    let device = semboost_model::test_device().autodiff();
    let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
    Trainer::new(model, schedule, config(max_steps, ema), CLIPS, device).unwrap()
}

fn run(trainer: &mut Trainer<ToyDenoiser>) -> Vec<f32> {
    let mut losses = Vec::new();
    trainer
        .run(&mut ToyData { poison: false }, &mut |_, stats| {
            losses.push(stats.loss);
            ControlFlow::Continue(())
        })
        .unwrap();
    losses
}

#[test]
fn loss_decreases() {
    let mut t = trainer(150, true);
    let losses = run(&mut t);
    let mean = |s: &[f32]| s.iter().sum::<f32>() / s.len() as f32;
    let (first, last) = (mean(&losses[..20]), mean(&losses[losses.len() - 20..]));
    assert!(last < 0.5 * first, "loss {first} → {last}");
    assert_eq!(t.steps_done(), 150);
}

#[test]
fn the_velocity_term_adds_to_the_same_first_loss() {
    let start = toy_model();
    let plain = run(&mut trainer_from(start.clone(), 1, false))[0];
    let device = semboost_model::test_device().autodiff();
    let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
    let with_velocity = TrainConfig {
        lambda_vel: 1.0,
        ..config(1, false)
    };
    let mut t = Trainer::new(start, schedule, with_velocity, CLIPS, device).unwrap();
    // Same weights, batch and draws: the x0 term is the same, the velocity term comes on top.
    let weighted = run(&mut t)[0];
    assert!(weighted > plain * 1.01, "{weighted} vs {plain}");
}

#[test]
fn resumed_run_repeats_the_uninterrupted_losses() {
    let start = toy_model();
    let full = run(&mut trainer_from(start.clone(), 12, true));

    let mut first_half = trainer_from(start, 6, true);
    let head = run(&mut first_half);
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("step-6");
    write_dir_atomically(&ckpt, |tmp| first_half.save(tmp)).unwrap();
    assert!(ckpt.join(STATE_FILE).exists());

    // A fresh model with other initial weights: everything must come from the checkpoint.
    let device = semboost_model::test_device().autodiff();
    let model = toy_model();
    let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
    let mut resumed = Trainer::resume(model, schedule, config(12, true), device, &ckpt).unwrap();
    assert_eq!(resumed.steps_done(), 6);
    let tail = run(&mut resumed);
    let joined: Vec<f32> = head.into_iter().chain(tail).collect();
    assert_eq!(joined, full, "resumed losses differ");
}

#[test]
fn nan_loss_stops_with_the_step_and_keeps_the_state() {
    let mut t = trainer(10, false);
    let mut data = ToyData { poison: false };
    t.step(&mut data).unwrap();
    let before = t.state();
    let err = t.step(&mut ToyData { poison: true }).unwrap_err();
    assert!(
        matches!(err, DiffusionError::NonFiniteLoss { step: 1, .. }),
        "{err}"
    );
    // The second step: step 2 as the log and the checkpoint names count.
    assert!(err.to_string().contains("at training step 2"), "{err}");
    assert_eq!(t.state(), before, "a failed step must not advance the run");
}

#[test]
fn bad_configs_and_checkpoints_are_rejected() {
    let json = serde_json::to_string(&config(3, false)).unwrap();
    let with_typo = json.replacen("\"batch_size\"", "\"batch_sise\"", 1);
    let err = serde_json::from_str::<TrainConfig>(&with_typo).unwrap_err();
    assert!(err.to_string().contains("batch_sise"), "{err}");

    let bad_lr = TrainConfig {
        lr: LrScheduleConfig {
            lr: -1.0,
            ..config(3, false).lr
        },
        ..config(3, false)
    };
    semboost_motion::assert_err!(bad_lr.validate(), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("lr must be > 0, got -1"));
    let bad_velocity = TrainConfig {
        lambda_vel: -0.5,
        ..config(3, false)
    };
    semboost_motion::assert_err!(bad_velocity.validate(), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("lambda_vel must be a finite weight ≥ 0, got -0.5"));

    let device = semboost_model::test_device().autodiff();
    let model = ToyDenoiserConfig::new(FEATURES).init(&device);
    let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
    let missing = tempfile::tempdir().unwrap();
    let err = Trainer::resume(model, schedule, config(3, false), device, missing.path())
        .err()
        .expect("resuming from an empty directory must fail");
    assert!(err.to_string().contains(STATE_FILE), "{err}");
}

#[test]
fn atomic_directory_write_replaces_and_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("ckpt");
    write_dir_atomically(&target, |tmp| {
        std::fs::write(tmp.join("a"), b"1").unwrap();
        Ok(())
    })
    .unwrap();
    write_dir_atomically(&target, |tmp| {
        std::fs::write(tmp.join("b"), b"2").unwrap();
        Ok(())
    })
    .unwrap();
    assert!(!target.join("a").exists() && target.join("b").exists());
    let failed = write_dir_atomically(&target, |_| {
        Err(DiffusionError::InvalidConfig("boom".into()))
    });
    assert!(failed.is_err() && target.join("b").exists());
    let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(leftovers, 1, "temporary directories must be removed");
}

/// An in-process data-parallel group: `ranks` threads sum their vectors under a lock (the
/// collective's contract, without the network).
struct ThreadGroup {
    rank: usize,
    ranks: usize,
    shared: std::sync::Arc<(std::sync::Mutex<Round>, std::sync::Condvar)>,
}

#[derive(Default)]
struct Round {
    arrived: usize,
    generation: u64,
    sum: Vec<f32>,
    result: Vec<f32>,
}

impl ThreadGroup {
    fn group(ranks: usize) -> Vec<ThreadGroup> {
        let shared = std::sync::Arc::new((
            std::sync::Mutex::new(Round::default()),
            std::sync::Condvar::new(),
        ));
        (0..ranks)
            .map(|rank| ThreadGroup {
                rank,
                ranks,
                shared: shared.clone(),
            })
            .collect()
    }
}

impl AllReduce for ThreadGroup {
    fn ranks(&self) -> usize {
        self.ranks
    }

    fn rank(&self) -> usize {
        self.rank
    }

    fn all_reduce_sum(
        &self,
        values: Vec<f32>,
        _operation: &str,
    ) -> Result<Vec<f32>, semboost_diffusion::train::AllReduceError> {
        let (lock, arrived) = &*self.shared;
        let mut round = lock.lock().unwrap();
        let generation = round.generation;
        if round.arrived == 0 {
            round.sum = values;
        } else {
            for (s, v) in round.sum.iter_mut().zip(values) {
                *s += v;
            }
        }
        round.arrived += 1;
        if round.arrived == self.ranks {
            round.result = std::mem::take(&mut round.sum);
            round.arrived = 0;
            round.generation += 1;
            arrived.notify_all();
        } else {
            while round.generation == generation {
                round = arrived.wait(round).unwrap();
            }
        }
        Ok(round.result.clone())
    }
}

fn weights(model: &ToyDenoiser) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl burn::module::ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
            self.0
                .extend(param.val().into_data().try_into_vec::<f32>().unwrap());
        }
    }
    let mut visitor = Collect(Vec::new());
    burn::module::Module::visit(model, &mut visitor);
    visitor.0
}

/// Largest |a − b| / max(|a|, |b|, 1e-3) over all weights.
fn max_relative_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(1e-3))
        .fold(0.0, f32::max)
}

/// The trajectories of one process at batch 4 and of two ranks at batch 2 each, from the same
/// weights: (single losses, single weights, each rank's losses and weights).
type Trajectories = (Vec<f32>, Vec<f32>, Vec<(Vec<f32>, Vec<f32>)>);

fn one_and_two_ranks(start: ToyDenoiser, steps: u64) -> Trajectories {
    let mut single = trainer_from(start.clone(), steps, true);
    let single_losses = run(&mut single);
    let ranks: Vec<(Vec<f32>, Vec<f32>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = ThreadGroup::group(2)
            .into_iter()
            .map(|group| {
                let start = start.clone();
                scope.spawn(move || {
                    let mut t = trainer_from(start, steps, true);
                    t.join_group(std::sync::Arc::new(group)).unwrap();
                    let losses = run(&mut t);
                    (losses, weights(t.model()))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    (single_losses, weights(single.model()), ranks)
}

/// From eight starting points, not one: which weight ends up worst depends on the start.
#[test]
fn two_ranks_of_half_a_batch_train_the_weights_of_one_process() {
    const STEPS: u64 = 20;
    for seed in 0..8 {
        let (single_losses, single_weights, ranks) =
            one_and_two_ranks(seeded_toy_model(seed), STEPS);
        assert_eq!(
            ranks[0].1, ranks[1].1,
            "seed {seed}: the ranks' weights must be equal"
        );
        let difference = max_relative_difference(&ranks[0].1, &single_weights);
        assert!(
            difference < 1e-5,
            "seed {seed}: weights differ by {difference} (relative)"
        );
        for (step, (a, b)) in single_losses.iter().zip(&ranks[0].0).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * a.abs(),
                "seed {seed}, step {step}: loss {a} vs {b}"
            );
        }
    }
}

/// Each group member tries to join a fresh 3-step trainer on its own thread, each with weights
/// of its own (seeded by its index); their errors.
fn join_errors(groups: Vec<ThreadGroup>) -> Vec<String> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = groups
            .into_iter()
            .enumerate()
            .map(|(member, group)| {
                scope.spawn(move || {
                    let model = seeded_toy_model(100 + member as u64);
                    let mut t = trainer_from(model, 3, false);
                    t.join_group(std::sync::Arc::new(group))
                        .unwrap_err()
                        .to_string()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

#[test]
fn a_group_that_disagrees_is_refused_before_the_first_step() {
    // Two ranks that claim the same rank number.
    let mut groups = ThreadGroup::group(2);
    groups[1].rank = 0;
    let errors = join_errors(groups);
    assert!(
        errors[0].contains("rank 0 was claimed by 2 processes"),
        "{}",
        errors[0]
    );

    // Two ranks whose weights differ (each member's trainer starts from its own seed).
    let errors = join_errors(ThreadGroup::group(2));
    assert!(
        errors[1].contains("differ from the group's"),
        "{}",
        errors[1]
    );

    // A batch smaller than the group.
    let mut t = trainer_from(toy_model(), 3, false);
    let err = t.join_group(std::sync::Arc::new(ThreadGroup::group(5).remove(0)));
    assert!(err
        .unwrap_err()
        .to_string()
        .contains("batch_size 4 is smaller than the 5"));
}
