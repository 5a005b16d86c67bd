//! Where an imported checkpoint came from (docs/design.md §Checkpoints): the `[source]` table
//! `semboost import` writes into `config.toml`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The `[source]` table of an imported checkpoint's `config.toml`: where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceSpec {
    /// The repository whose release this is (`blackgold3/SemanticBoost`, …).
    pub repo: String,
    /// `Predictor` mode (`camd`, `ncamd`, …) or `mdm`.
    pub mode: String,
    /// The checkpoint file, absolute.
    pub file: PathBuf,
    /// Its SHA-256, hex.
    pub sha256: String,
    /// The config file it was read with.
    pub config: PathBuf,
    /// The CLIP file given, or where the CLIP tensors came from.
    pub clip: String,
    /// The guidance scale the repo samples with.
    pub guidance: f32,
}
