//! Loading a checkpoint directory for sampling (docs/design.md §Checkpoints): every file is
//! checked, a missing one is named, and every tensor's name and shape must match the model
//! `config.toml` builds; and the text condition of captions from whichever encoder it uses.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use semboost_model::text::{CaptionTokenizer, CaptionTokenizerConfig, TextWarning};
use semboost_model::TextCondition;
use semboost_motion::cleanup::CleanupConfig;
use semboost_motion::dataset::FeatureStats;
use semboost_motion::io::npy;

use super::LoadedModel;
use crate::checkpoint::text::{encode_frozen, load_frozen_encoder};
use crate::checkpoint::{
    ckpt_err, read_meta, ExperimentConfig, TextDenoiser, CONFIG_FILE, MEAN_FILE, META_FILE,
    STD_FILE, TOKENIZER_FILE,
};
use crate::error::{DiffusionError, Result};
use crate::train::trainer::{EMA_FILE, MODEL_FILE};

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
        if let Some(name) = semboost_model::finite_weights::non_finite_param(&model) {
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
            cleanup: Some(CleanupConfig::default()),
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
