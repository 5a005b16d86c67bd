//! Typed errors of the diffusion crate (the CLI turns them into one clear line).

use std::path::PathBuf;

/// Everything that can go wrong while building schedules, sampling or training.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// A schedule, respacing or sampler parameter is out of range.
    #[error("invalid diffusion configuration: {0}")]
    InvalidConfig(String),

    /// A config or input file cannot be read or parsed (the message says which key or line).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },

    /// A generation or editing request is impossible (segment lengths, keep ranges, joints,
    /// input width); checked before any sampling.
    #[error("invalid input: {0}")]
    InvalidInput(String),

    /// A tensor handed to the sampler or the loss has the wrong shape.
    #[error("shape mismatch in {what}: expected {expected}, got {got:?}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// The expected shape, in words.
        expected: String,
        /// The shape received.
        got: Vec<usize>,
    },

    /// The loss became NaN or infinite; training stops so the last good checkpoint survives.
    #[error("non-finite loss {loss} at training step {}", step + 1)]
    NonFiniteLoss {
        /// The optimiser step (0-based) whose loss was not finite. The message counts from 1,
        /// as `log.jsonl` and the checkpoint names do (a run's first step is step 1).
        step: u64,
        /// The offending value.
        loss: f32,
    },

    /// The gradient norm became NaN or infinite although the loss was finite.
    #[error("non-finite gradient norm at training step {}", step + 1)]
    NonFiniteGradient {
        /// The optimiser step (0-based; the message counts from 1, as `NonFiniteLoss`'s).
        step: u64,
    },

    /// The training data source failed (reading a clip, cropping, tokenising).
    #[error("training data: {0}")]
    Data(#[source] Box<dyn std::error::Error + Send + Sync>),

    /// The progress callback asked to stop (e.g. Ctrl-C).
    #[error("cancelled at step {step}")]
    Cancelled {
        /// The step at which the caller asked to stop.
        step: usize,
    },

    /// Data-parallel training: the ranks could not sum their gradients, or they disagree.
    #[error("data-parallel training, rank {rank}: {cause}")]
    DataParallel {
        /// This process's rank.
        rank: usize,
        /// What went wrong (a timeout names the operation and the wait).
        cause: Box<dyn std::error::Error + Send + Sync>,
    },

    /// An output path or directory breaks the output rules (semboost_motion::io).
    #[error(transparent)]
    Output(#[from] semboost_motion::io::OutputError),

    /// A checkpoint file could not be read or written.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file or directory.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Shorthand result type.
pub type Result<T> = std::result::Result<T, DiffusionError>;

impl DiffusionError {
    pub(crate) fn config(message: impl Into<String>) -> Self {
        Self::InvalidConfig(message.into())
    }

    pub(crate) fn input(message: impl Into<String>) -> Self {
        Self::InvalidInput(message.into())
    }

    pub(crate) fn checkpoint(path: impl Into<PathBuf>, message: impl ToString) -> Self {
        Self::Checkpoint {
            path: path.into(),
            message: message.to_string(),
        }
    }

    pub(crate) fn shape(what: &'static str, expected: impl Into<String>, got: &[usize]) -> Self {
        Self::Shape {
            what,
            expected: expected.into(),
            got: got.to_vec(),
        }
    }
}
