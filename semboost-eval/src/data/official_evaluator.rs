//! Which evaluator `semboost eval` scores with: one `semboost evaluator train` wrote, or the
//! reference's own (EricGuo5513/text-to-motion: `checkpoints/t2m/text_mot_match/model/finest.tar`,
//! `checkpoints/t2m/Comp_v6_KLD01/meta/{mean,std}.npy`, `glove/our_vab_*`), told apart by what
//! the folder holds. The official one is wrapped as a [`DatasetEvaluator`] so the evaluation run
//! does not care which it got: motions are normalised with the evaluator's meta mean/std (as
//! `Text2MotionDatasetV2` and MDM's `eval_humanml` normalise for it), captions go through GloVe
//! with the POS tags of the dataset's `texts/*.txt` lines.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::tensor::Device;
use semboost_motion::dataset::FeatureStats;

use super::dataset_evaluator::{check_stats, DatasetEvaluator};
use super::evaluator_words::EvaluatorWords;
use crate::error::EvalError;
use crate::evaluator::{
    EvaluatorError, EvaluatorTrainingConfig, OfficialEvaluator, OfficialEvaluatorFiles,
    EVALUATOR_CONFIG_FILE,
};

/// Where an evaluator comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EvaluatorSource {
    /// A directory `semboost evaluator train` wrote.
    Ours(PathBuf),
    /// The reference's files.
    Official(OfficialEvaluatorFiles),
}

impl EvaluatorSource {
    /// Tells the two apart by the files in `dir`: `evaluator.json` is ours; `finest.tar`,
    /// `text_mot_match/` or `Comp_v6_KLD01/meta/` is the reference's layout, whose files are
    /// then located (GloVe in `glove_dir` when given, else beside `checkpoints/`).
    pub fn detect(dir: &Path, glove_dir: Option<&Path>) -> Result<Self, EvalError> {
        if !dir.is_dir() {
            return Err(EvalError::Evaluator(EvaluatorError::Missing {
                path: dir.to_path_buf(),
                what: "the evaluator: a directory `semboost evaluator train` wrote, or the \
                       reference's checkpoints/t2m",
            }));
        }
        if dir.join(EVALUATOR_CONFIG_FILE).is_file() {
            if let Some(glove) = glove_dir {
                return Err(EvalError::Config(format!(
                    "--glove {}: {} is an evaluator semboost trained (it has {EVALUATOR_CONFIG_FILE}), \
                     which brings its own word vectors; --glove is for the official evaluator",
                    glove.display(),
                    dir.display()
                )));
            }
            return Ok(Self::Ours(dir.to_path_buf()));
        }
        if OfficialEvaluatorFiles::looks_official(dir) {
            return Ok(Self::Official(OfficialEvaluatorFiles::locate_with_glove(
                dir, glove_dir,
            )?));
        }
        Err(EvalError::Config(format!(
            "{}: neither an evaluator semboost trained (no {EVALUATOR_CONFIG_FILE}) nor the \
             reference's checkpoints/t2m (no text_mot_match/model/finest.tar)",
            dir.display()
        )))
    }

    /// Loads the evaluator onto `device`.
    pub fn load(&self, device: &Device) -> Result<DatasetEvaluator, EvalError> {
        match self {
            Self::Ours(dir) => DatasetEvaluator::load(dir, device),
            Self::Official(files) => {
                DatasetEvaluator::from_official(OfficialEvaluator::load(files, device)?)
            }
        }
    }

    /// One line for reports.
    pub fn describe(&self) -> String {
        match self {
            Self::Ours(dir) => format!("{} (ours, contrastive)", dir.display()),
            Self::Official(files) => format!(
                "the official T2M evaluator ({}, GloVe {})",
                files.checkpoint.display(),
                files.glove_dir.display()
            ),
        }
    }
}

impl DatasetEvaluator {
    /// Wraps the reference's evaluator; its sizes are recorded as read from the weights.
    pub fn from_official(official: OfficialEvaluator) -> Result<Self, EvalError> {
        let OfficialEvaluator {
            evaluator,
            normalization,
            words,
        } = official;
        let mut config = EvaluatorTrainingConfig::new(evaluator.pose_dim(), words.dim());
        config.d_pos = evaluator.text_encoder.d_pos();
        config.movement_hidden = evaluator.movement_encoder.main_0.weight.dims()[0];
        config.movement_latent = evaluator.movement_encoder.d_output();
        // burn's Linear weight is (in, out).
        config.text_hidden = evaluator.text_encoder.input_emb.weight.dims()[1];
        config.motion_hidden = evaluator.motion_encoder.input_emb.weight.dims()[1];
        config.coemb = evaluator.coemb_dim();
        // The reference trains with a frozen, pre-trained movement encoder.
        config.train_movement_encoder = false;
        let stats = FeatureStats {
            mean: normalization.mean,
            std: normalization.std,
        };
        check_stats(&stats, config.pose_dim, "the official evaluator's meta")?;
        Ok(Self {
            evaluator,
            config,
            stats,
            words: EvaluatorWords::Glove(Arc::new(words)),
        })
    }

    /// [`EvaluatorSource::detect`] then [`EvaluatorSource::load`].
    pub fn open(dir: &Path, glove_dir: Option<&Path>, device: &Device) -> Result<Self, EvalError> {
        EvaluatorSource::detect(dir, glove_dir)?.load(device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_names_what_it_looked_for() {
        let dir = tempfile::tempdir().unwrap();
        let err = EvaluatorSource::detect(dir.path(), None).unwrap_err();
        assert!(err.to_string().contains("finest.tar"), "{err}");
        let err = EvaluatorSource::detect(&dir.path().join("none"), None).unwrap_err();
        assert!(err.to_string().contains("not found"), "{err}");
        std::fs::create_dir_all(dir.path().join("Comp_v6_KLD01/meta")).unwrap();
        let err = EvaluatorSource::detect(dir.path(), None).unwrap_err();
        assert!(
            err.to_string().contains("text_mot_match/model/finest.tar"),
            "{err}"
        );
    }

    #[test]
    fn glove_flag_is_refused_for_our_evaluators() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(EVALUATOR_CONFIG_FILE), "{}").unwrap();
        let err = EvaluatorSource::detect(dir.path(), Some(Path::new("g"))).unwrap_err();
        assert!(err.to_string().contains("--glove"), "{err}");
        assert_eq!(
            EvaluatorSource::detect(dir.path(), None).unwrap(),
            EvaluatorSource::Ours(dir.path().to_path_buf())
        );
    }
}
