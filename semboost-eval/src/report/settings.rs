//! How an evaluation's numbers were produced, as its report records them.

use serde::{Deserialize, Serialize};

/// MultiModality settings (expensive: texts × repeats extra generations per replication).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiModalityOptions {
    /// Texts (clamped to the test samples).
    pub texts: usize,
    /// Generations per text.
    pub repeats: usize,
}

/// How the numbers were produced (printed under the table).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportSettings {
    /// Dataset directory.
    pub dataset: String,
    /// Split evaluated.
    pub split: String,
    /// Samples in the split (after the length filter).
    pub clips: usize,
    /// Replications.
    pub replications: usize,
    /// Seed.
    pub seed: u64,
    /// Longest evaluated crop in frames.
    pub window: usize,
    /// R-precision batch.
    pub r_precision_batch: usize,
    /// Diversity pairs.
    pub diversity_times: usize,
    /// MultiModality settings, when computed.
    pub multimodality: Option<MultiModalityOptions>,
    /// Evaluator directory and word features.
    pub evaluator: String,
    /// Sampler description (kind, steps, guidance).
    pub generation: String,
}
