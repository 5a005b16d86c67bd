//! Errors of the metric computations.

use thiserror::Error;

/// Why a metric could not be computed. Every variant names the input and the problem.
#[derive(Debug, Error)]
pub enum MetricsError {
    /// A buffer's length does not match the declared shape.
    #[error("{what}: {len} values do not form a ({rows}, {dim}) matrix")]
    ShapeMismatch {
        /// Which input.
        what: String,
        /// Number of values given.
        len: usize,
        /// Declared rows.
        rows: usize,
        /// Declared columns.
        dim: usize,
    },
    /// An embedding wider than `limits::MAX_EMBEDDING_DIM` (FID's covariances are dim × dim).
    #[error("{what}: embeddings {dim} wide; at most {max} are accepted (limits::MAX_EMBEDDING_DIM; the T2M evaluator's are 512)")]
    TooWide {
        /// Which input.
        what: String,
        /// Its width.
        dim: usize,
        /// The limit.
        max: usize,
    },
    /// Two inputs that must share their embedding width do not.
    #[error("embedding widths differ: {left} has dim {left_dim}, {right} has dim {right_dim}")]
    DimMismatch {
        /// First input.
        left: String,
        /// Its width.
        left_dim: usize,
        /// Second input.
        right: String,
        /// Its width.
        right_dim: usize,
    },
    /// Two inputs that pair row by row have different row counts.
    #[error("{left} has {left_rows} rows but {right} has {right_rows}; they pair row by row")]
    RowMismatch {
        /// First input.
        left: String,
        /// Its rows.
        left_rows: usize,
        /// Second input.
        right: String,
        /// Its rows.
        right_rows: usize,
    },
    /// Not enough samples for the statistic.
    #[error("{what}: {have} samples, but {need} are needed ({why})")]
    TooFewSamples {
        /// Which input.
        what: String,
        /// Samples given.
        have: usize,
        /// Samples needed.
        need: usize,
        /// The rule that asks for them.
        why: &'static str,
    },
    /// A NaN or infinite value.
    #[error("{what}: non-finite value {value} at row {row}, column {col}")]
    NonFinite {
        /// Which input.
        what: String,
        /// Row of the first bad value.
        row: usize,
        /// Column of the first bad value.
        col: usize,
        /// The value.
        value: f32,
    },
    /// An index array points outside its input.
    #[error("{what}: index {index} is out of range for {len} samples")]
    IndexOutOfRange {
        /// Which index array.
        what: String,
        /// The bad index.
        index: usize,
        /// Number of samples.
        len: usize,
    },
    /// Paired index arrays differ in length.
    #[error("{what}: first and second index arrays differ in length ({first} vs {second})")]
    IndexLengthMismatch {
        /// Which pair.
        what: String,
        /// Length of the first.
        first: usize,
        /// Length of the second.
        second: usize,
    },
    /// The Fréchet distance could not be formed even after the ε retry.
    #[error("FID: {0}")]
    Fid(String),
    /// Replication statistics over nothing.
    #[error("replication statistics need at least one value per metric")]
    NoReplications,
}
