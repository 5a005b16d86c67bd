//! Writing a checkpoint directory from a [`Trainer`] and loading one for sampling.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use semboost_enhance::dataset::FeatureStats;
use semboost_enhance::io::npy;
use semboost_model::text::{CaptionTokenizer, CaptionTokenizerConfig, TextWarning};
use semboost_model::TextCondition;
use serde::{Deserialize, Serialize};

use crate::checkpoint::config::ExperimentConfig;
use crate::checkpoint::model::TextDenoiser;
use crate::checkpoint::text::{encode_frozen, load_frozen_encoder, CachedFrozenEncoder};
use crate::error::{DiffusionError, Result};
use crate::train::trainer::{write_dir_atomically, EMA_FILE, MODEL_FILE};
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

fn ckpt_err(path: &Path, e: impl ToString) -> DiffusionError {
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
    semboost_enhance::io::atomic_write_bytes(path, bytes).map_err(|e| ckpt_err(path, e))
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

/// A checkpoint loaded for sampling.
#[derive(Debug)]
pub struct LoadedModel {
    /// Where it came from.
    pub dir: PathBuf,
    /// Its `config.toml`.
    pub config: ExperimentConfig,
    /// The sampling weights (the EMA when the run kept one).
    pub model: TextDenoiser,
    /// The learned encoder's vocabulary (a placeholder of [PAD]/[UNK] when `text_encoder` is
    /// set; [`LoadedModel::encode_texts`] picks the right path for both kinds).
    pub tokenizer: CaptionTokenizer,
    /// The frozen pretrained encoder (`[text] kind = "clip" | "minilm"`), loaded from the path
    /// the checkpoint records.
    pub text_encoder: Option<CachedFrozenEncoder>,
    /// The statistics to denormalise with.
    pub stats: FeatureStats,
    /// `meta.json`, when present.
    pub meta: Option<CheckpointMeta>,
}

impl LoadedModel {
    /// Loads `dir` onto `device`. Every file is checked: a missing one is named, and every
    /// tensor's name and shape must match the model `config.toml` builds.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        if !dir.is_dir() {
            return Err(ckpt_err(dir, "checkpoint directory not found"));
        }
        let config = ExperimentConfig::from_file(&require(dir, CONFIG_FILE)?)?;
        // A frozen encoder is loaded from the path config.toml records (relative: to `dir`).
        let text_encoder = load_frozen_encoder(&config.text, dir, device)?;
        let tokenizer = if text_encoder.is_some() {
            placeholder_tokenizer()?
        } else {
            let tokenizer_path = require(dir, TOKENIZER_FILE)?;
            let tokenizer = CaptionTokenizer::from_file(&tokenizer_path)
                .map_err(|e| ckpt_err(&tokenizer_path, e))?;
            check_subject_rule(&tokenizer, &config, &tokenizer_path)?;
            tokenizer
        };
        let stats = read_stats(dir, config.data.features)?;
        let weights = [EMA_FILE, MODEL_FILE]
            .iter()
            .map(|f| dir.join(f))
            .find(|p| p.is_file())
            .ok_or_else(|| {
                ckpt_err(
                    dir,
                    format!("no weights: neither {EMA_FILE} nor {MODEL_FILE}"),
                )
            })?;
        let template = TextDenoiser::init(&config, tokenizer.vocab_size(), device)?;
        let bytes = std::fs::read(&weights).map_err(|e| ckpt_err(&weights, e))?;
        let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes))
            .map_err(|e| ckpt_err(&weights, e))?;
        let model = template
            .try_load_record(record)
            .map_err(|e| ckpt_err(&weights, format!("weights do not match config.toml: {e}")))?;
        if let Some(name) = semboost_model::params::non_finite_param(&model) {
            return Err(ckpt_err(
                &weights,
                format!("a weight of `{name}` holds NaN or infinite values"),
            ));
        }
        let meta = dir
            .join(META_FILE)
            .is_file()
            .then(|| read_meta(dir))
            .transpose()?;
        Ok(Self {
            dir: dir.to_path_buf(),
            config,
            model,
            tokenizer,
            text_encoder,
            stats,
            meta,
        })
    }

    /// The captions of `texts` that the checkpoint's encoder would truncate, so a command can say
    /// so before sampling (README "Errors and limits": lossy steps are reported). A frozen
    /// encoder's result is cached, so the encoding that follows costs nothing extra.
    pub fn caption_warnings(&self, texts: &[&str]) -> Result<Vec<TextWarning>> {
        let warnings = match &self.text_encoder {
            Some(encoder) => {
                semboost_model::text::TextEncoder::encode(encoder.as_ref(), texts)
                    .map_err(|e| DiffusionError::Data(Box::new(e)))?
                    .warnings
            }
            None => {
                self.tokenizer
                    .tokenize(texts, self.config.text.max_tokens)
                    .map_err(|e| DiffusionError::Data(Box::new(e)))?
                    .warnings
            }
        };
        Ok(warnings)
    }

    /// The text condition of `texts` from whichever encoder the checkpoint uses.
    ///
    /// # Shapes
    /// - `texts`: B captions → sentence `(B, D)`, words `(B, K, D)`, mask `(B, K)`
    pub fn encode_texts(&self, texts: &[&str]) -> Result<TextCondition> {
        if let Some(encoder) = &self.text_encoder {
            let device = semboost_model::text::TextEncoder::device(encoder.as_ref());
            return encode_frozen(encoder, texts, &device);
        }
        let tokens = self
            .tokenizer
            .tokenize(texts, self.config.text.max_tokens)
            .map_err(|e| DiffusionError::Data(Box::new(e)))?;
        Ok(self.model.encode(&tokens))
    }
}

/// `tokenizer.json` folds subjects into "a person" exactly when config.toml says so, so that a
/// hand-edited file cannot make the encoder read captions other than the way it was trained.
fn check_subject_rule(
    tokenizer: &CaptionTokenizer,
    config: &ExperimentConfig,
    path: &Path,
) -> Result<()> {
    let wanted = config.text.canonical_subjects;
    if tokenizer.canonicalizes_subjects() == wanted {
        return Ok(());
    }
    let has = if wanted { "lacks" } else { "has" };
    Err(ckpt_err(
        path,
        format!(
            "its normalizer {has} the subject rule (semboost_model::text::subject), but \
             config.toml's [text] canonical_subjects = {wanted}"
        ),
    ))
}

/// A vocabulary of only [PAD] and [UNK], for checkpoints without a learned encoder.
fn placeholder_tokenizer() -> Result<CaptionTokenizer> {
    CaptionTokenizer::train(&["[UNK]"], &CaptionTokenizerConfig::new())
        .map_err(|e| DiffusionError::config(format!("placeholder tokenizer: {e}")))
}

fn require(dir: &Path, name: &str) -> Result<PathBuf> {
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(ckpt_err(&path, "missing checkpoint file"))
    }
}

fn read_stats(dir: &Path, dim: usize) -> Result<FeatureStats> {
    let read = |name: &str| -> Result<Vec<f32>> {
        let path = require(dir, name)?;
        let array = npy::read_array(&path).map_err(|e| ckpt_err(&path, e))?;
        if array.shape != [dim] {
            return Err(ckpt_err(
                &path,
                format!("shape {:?}, expected ({dim},)", array.shape),
            ));
        }
        Ok(array.data)
    };
    let stats = FeatureStats {
        mean: read(MEAN_FILE)?,
        std: read(STD_FILE)?,
    };
    match stats.problem() {
        Some(problem) => {
            let file = if problem.starts_with("mean") {
                MEAN_FILE
            } else {
                STD_FILE
            };
            Err(ckpt_err(&dir.join(file), problem))
        }
        None => Ok(stats),
    }
}
