//! The TOML configuration of a training run, which is also the `config.toml` of each of its
//! checkpoints (complete enough to rebuild model, text encoder and diffusion). Every table
//! rejects unknown keys, naming them.

use std::path::Path;

use semboost_model::DenoiserSpec;
use serde::{Deserialize, Serialize};

use crate::data::DataConfig;
use crate::error::{DiffusionError, Result};
use crate::schedule::ScheduleConfig;
use crate::train::TrainConfig;

/// Default number of step checkpoints a run keeps (besides the best).
pub const DEFAULT_KEEP_LAST: usize = 3;

/// Which text encoder conditions the denoiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TextEncoderKind {
    /// Word-level tokenizer trained on the captions + a small transformer trained jointly.
    #[default]
    Learned,
    /// Frozen CLIP ViT-B/32 text tower (the paper's and MDM's encoder), weights from `weights`.
    Clip,
    /// Frozen all-MiniLM-L6-v2 (`scripts/fetch-minilm.sh`), weights from `weights`.
    Minilm,
}

impl TextEncoderKind {
    /// Whether the encoder is pretrained and frozen (no gradients, not in the optimiser; each
    /// caption is encoded once and cached).
    pub fn is_frozen(self) -> bool {
        !matches!(self, TextEncoderKind::Learned)
    }

    /// The name used in the `[text] kind` key.
    pub fn name(self) -> &'static str {
        match self {
            TextEncoderKind::Learned => "learned",
            TextEncoderKind::Clip => "clip",
            TextEncoderKind::Minilm => "minilm",
        }
    }
}

/// The `[text]` table.
///
/// With `kind = "learned"` every size key describes the encoder trained with the denoiser.
/// With `kind = "clip"` or `"minilm"` the encoder is pretrained and frozen: `weights` names its
/// files (relative to the config file; a checkpoint records the resolved path), `d_model` must
/// equal the width of its embeddings (512 for CLIP ViT-B/32, 384 for MiniLM), `max_tokens` is
/// MiniLM's token rows (CLIP always uses 77) and the other size keys are ignored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextSpec {
    /// Encoder family.
    #[serde(default)]
    pub kind: TextEncoderKind,
    /// Pretrained weights of a frozen encoder: a CLIP directory or weight file
    /// (`ClipEncoder::load`), or a MiniLM directory (`MiniLmEncoder::load`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<std::path::PathBuf>,
    /// Width D (= the denoiser's `text_dim`).
    pub d_model: usize,
    /// Attention heads.
    #[serde(default = "default_heads")]
    pub n_heads: usize,
    /// Transformer layers.
    #[serde(default = "default_layers")]
    pub n_layers: usize,
    /// Feed-forward width (learned encoder only).
    #[serde(default)]
    pub d_ff: usize,
    /// Token rows K.
    #[serde(default = "default_tokens")]
    pub max_tokens: usize,
    /// Dropout while training (0 keeps a resumed run bit-identical: burn's dropout draws from
    /// the backend RNG, which is not part of the checkpoint).
    #[serde(default)]
    pub dropout: f64,
    /// Largest vocabulary, [PAD] and [UNK] included.
    #[serde(default = "default_vocab")]
    pub vocab_size: usize,
    /// Words seen fewer times become [UNK].
    #[serde(default = "default_min_frequency")]
    pub min_frequency: u64,
    /// Learned encoder only: its tokenizer reads "somebody", "a man", "the woman" … as "a person"
    /// (`semboost_model::text::subject`), in training and at inference. A checkpoint's
    /// `tokenizer.json` must agree with it.
    #[serde(default, skip_serializing_if = "is_false")]
    pub canonical_subjects: bool,
}

impl TextSpec {
    /// Checks that the keys fit the encoder kind.
    pub fn validate(&self) -> Result<()> {
        let kind = self.kind.name();
        let problem = match (self.kind.is_frozen(), &self.weights) {
            (true, None) => Some(format!(
                "[text] kind = \"{kind}\" needs `weights` (the pretrained encoder's files)"
            )),
            (false, Some(_)) => Some(
                "[text] `weights` is only for a frozen encoder (kind = \"clip\" or \"minilm\")"
                    .to_string(),
            ),
            (true, _) if self.canonical_subjects => Some(format!(
                "[text] canonical_subjects is for the learned encoder's tokenizer, not kind = \"{kind}\""
            )),
            (false, None) if self.d_ff == 0 => {
                Some("[text] d_ff must be ≥ 1 for the learned encoder".to_string())
            }
            _ if self.d_model == 0 => Some("[text] d_model must be ≥ 1".to_string()),
            _ => None,
        };
        problem.map_or(Ok(()), |p| Err(DiffusionError::config(p)))
    }
}

fn is_false(value: &bool) -> bool {
    !value
}

fn default_heads() -> usize {
    4
}
fn default_layers() -> usize {
    2
}
fn default_tokens() -> usize {
    32
}
fn default_vocab() -> usize {
    8192
}
fn default_min_frequency() -> u64 {
    1
}

/// The `[run]` table: bookkeeping of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Run directory (checkpoints, log); relative paths are relative to the config file.
    pub out_dir: std::path::PathBuf,
    /// Write a checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    /// Step checkpoints to keep (the best is kept besides).
    #[serde(default = "default_keep_last")]
    pub keep_last: usize,
    /// Append a JSONL log line every this many steps.
    #[serde(default = "one")]
    pub log_every: u64,
}

fn default_keep_last() -> usize {
    DEFAULT_KEEP_LAST
}
fn one() -> u64 {
    1
}

/// Everything a run needs; written unchanged as each checkpoint's `config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Denoiser preset and overrides (`semboost_model::DenoiserSpec`).
    pub model: DenoiserSpec,
    /// Text encoder.
    pub text: TextSpec,
    /// Noise schedule.
    #[serde(default)]
    pub diffusion: ScheduleConfig,
    /// Training data.
    pub data: DataConfig,
    /// Optimiser, schedule, batch, steps, seed.
    pub train: TrainConfig,
    /// Run directory and checkpoint cadence.
    pub run: RunConfig,
    /// Where an imported checkpoint came from (`semboost import`); absent for trained ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<crate::checkpoint::source::SourceSpec>,
}

impl ExperimentConfig {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self> {
        let config: Self = toml::from_str(text).map_err(|e| DiffusionError::File {
            path: origin.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Reads and parses a TOML file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = semboost_motion::io::read_text(path).map_err(|e| DiffusionError::File {
            path: path.to_path_buf(),
            message: format!("cannot read the config: {e}"),
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The TOML text of this config.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self)
            .map_err(|e| DiffusionError::config(format!("config to TOML: {e}")))
    }

    /// Checks every table.
    pub fn validate(&self) -> Result<()> {
        self.text.validate()?;
        self.data.validate()?;
        self.train.validate()?;
        if self.run.checkpoint_every == 0 || self.run.log_every == 0 {
            return Err(DiffusionError::config(
                "[run] checkpoint_every and log_every must be ≥ 1",
            ));
        }
        if self.run.keep_last == 0 {
            return Err(DiffusionError::config("[run] keep_last must be ≥ 1"));
        }
        if let Some(f) = self.model.input_feats {
            if f != self.data.features {
                return Err(DiffusionError::config(format!(
                    "[model] input_feats = {f} but [data] features = {}",
                    self.data.features
                )));
            }
        }
        if let Some(d) = self.model.text_dim {
            if d != self.text.d_model {
                return Err(DiffusionError::config(format!(
                    "[model] text_dim = {d} but [text] d_model = {}",
                    self.text.d_model
                )));
            }
        }
        Ok(())
    }

    /// The denoiser spec with the widths the other tables imply filled in.
    pub fn resolved_model(&self) -> DenoiserSpec {
        let mut spec = self.model.clone();
        spec.input_feats = Some(self.data.features);
        spec.text_dim = Some(self.text.d_model);
        spec
    }
}
