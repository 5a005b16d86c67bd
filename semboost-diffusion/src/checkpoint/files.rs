//! Writing a checkpoint directory from a [`Trainer`], and its `meta.json` (loading one for
//! sampling is [`crate::pipeline::LoadedModel::load`]).

use std::path::Path;

use semboost_model::text::CaptionTokenizer;
use semboost_motion::dataset::FeatureStats;
use semboost_motion::io::npy;
use serde::{Deserialize, Serialize};

use crate::checkpoint::config::ExperimentConfig;
use crate::checkpoint::model::TextDenoiser;
use crate::error::{DiffusionError, Result};
use crate::train::trainer::write_dir_atomically;
use crate::train::Trainer;

/// The run's configuration.
pub const CONFIG_FILE: &str = "config.toml";
/// The learned encoder's vocabulary.
pub const TOKENIZER_FILE: &str = "tokenizer.json";
/// Feature means (F,).
pub const MEAN_FILE: &str = "mean.npy";
/// Feature standard deviations (F,).
pub const STD_FILE: &str = "std.npy";
/// Step, loss, revision, evaluation.
pub const META_FILE: &str = "meta.json";
/// Every file a checkpoint directory written by `train` or `import` may hold at its top level.
pub const CHECKPOINT_FILES: [&str; 9] = [
    CONFIG_FILE,
    TOKENIZER_FILE,
    MEAN_FILE,
    STD_FILE,
    META_FILE,
    crate::train::trainer::MODEL_FILE,
    crate::train::trainer::EMA_FILE,
    crate::train::trainer::OPTIMIZER_FILE,
    crate::train::trainer::STATE_FILE,
];
/// Layout version of [`CheckpointMeta`].
pub const META_FORMAT: u32 = 1;

/// `meta.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Layout version, [`META_FORMAT`].
    pub format: u32,
    /// Optimiser steps done.
    pub step: u64,
    /// Loss of the last step.
    pub loss: Option<f32>,
    /// Mean loss since the previous checkpoint (what "best" is judged by).
    pub mean_loss: Option<f32>,
    /// `git rev-parse HEAD` of the code that trained it, when known.
    #[serde(default)]
    pub git_revision: Option<String>,
    /// Seconds of training so far (over all resumed segments).
    #[serde(default)]
    pub train_seconds: Option<f64>,
    /// Evaluation summary (metrics of #8), when run.
    #[serde(default)]
    pub evaluation: Option<serde_json::Value>,
}

impl CheckpointMeta {
    /// Metadata for a checkpoint at `step`.
    pub fn new(step: u64, loss: Option<f32>, mean_loss: Option<f32>) -> Self {
        Self {
            format: META_FORMAT,
            step,
            loss,
            mean_loss,
            git_revision: None,
            train_seconds: None,
            evaluation: None,
        }
    }
}

pub(crate) fn ckpt_err(path: &Path, e: impl ToString) -> DiffusionError {
    DiffusionError::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `dir` atomically: the trainer's state plus config, tokenizer (learned encoder only:
/// `None` for a frozen one), statistics and meta.
pub fn save_checkpoint(
    dir: &Path,
    trainer: &Trainer<TextDenoiser>,
    config: &ExperimentConfig,
    tokenizer: Option<&CaptionTokenizer>,
    stats: &FeatureStats,
    meta: &CheckpointMeta,
) -> Result<()> {
    let toml = config.to_toml()?;
    let meta_json =
        serde_json::to_vec_pretty(meta).map_err(|e| ckpt_err(&dir.join(META_FILE), e))?;
    write_dir_atomically(dir, |tmp| {
        trainer.save(tmp)?;
        write_bytes(&tmp.join(CONFIG_FILE), toml.as_bytes())?;
        if let Some(tokenizer) = tokenizer {
            let path = tmp.join(TOKENIZER_FILE);
            tokenizer.save(&path).map_err(|e| ckpt_err(&path, e))?;
        }
        write_stats(tmp, stats)?;
        write_bytes(&tmp.join(META_FILE), &meta_json)
    })
}

pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    semboost_motion::io::atomic_write_bytes(path, bytes).map_err(|e| ckpt_err(path, e))
}

pub(crate) fn write_stats(dir: &Path, stats: &FeatureStats) -> Result<()> {
    for (name, values) in [(MEAN_FILE, &stats.mean), (STD_FILE, &stats.std)] {
        let path = dir.join(name);
        npy::write_f32(&path, &[values.len()], values).map_err(|e| ckpt_err(&path, e))?;
    }
    Ok(())
}

/// Reads `meta.json` of a checkpoint.
pub fn read_meta(dir: &Path) -> Result<CheckpointMeta> {
    let path = dir.join(META_FILE);
    let bytes = std::fs::read(&path).map_err(|e| ckpt_err(&path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| ckpt_err(&path, e))
}
