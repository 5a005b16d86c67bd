//! A checkpoint loaded for sampling, and everything it does, in one place: [`LoadedModel::load`]
//! ([`load`](self::load)), text → motion ([`LoadedModel::generate`]), editing
//! ([`LoadedModel::edit_motion`], [`LoadedModel::edit_features`]), spatial control
//! ([`LoadedModel::generate_controlled`]), long motions ([`LoadedModel::generate_long`]) and the model built
//! into the binary ([`LoadedModel::shipped`], default feature `shipped-model`).
//!
//! Every door — the `semboost` CLI, `semboost serve` and a library user — samples through these
//! methods, so the same prompt, seed and settings give the same motion everywhere, foot-contact
//! cleanup included ([`LoadedModel::cleanup`], on by default for generated motions; edits keep
//! what they keep and are never cleaned up). Files are written by `semboost-render`'s one
//! exporter.

mod control;
mod edit;
mod generate;
mod load;
mod long_motion;
#[cfg(feature = "shipped-model")]
mod shipped;

use std::path::PathBuf;

use semboost_model::text::CaptionTokenizer;
use semboost_motion::cleanup::CleanupConfig;
use semboost_motion::dataset::FeatureStats;

use crate::checkpoint::{CachedFrozenEncoder, CheckpointMeta, ExperimentConfig, TextDenoiser};

pub use control::{ControlledMotion, HEADING_LEG_M};
pub use edit::{EditRequest, EditSource, EditedMotion};
pub use generate::{frames_for_seconds, GeneratedMotion};
#[cfg(feature = "shipped-model")]
pub use shipped::{
    checkpoint_or_default, default_checkpoint, MODEL_DIR_ENV, SHIPPED_MODEL, SHIPPED_MODEL_FILES,
};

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
    /// The foot-contact cleanup applied to every generated motion's joints
    /// ([`semboost_motion::cleanup`]: smoothing, bone lengths, planted feet, floor); `None`
    /// gives the joints as the model made them (the CLI's `--raw-joints`). Default: on.
    pub cleanup: Option<CleanupConfig>,
}
