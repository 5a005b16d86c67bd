//! Errors of evaluation runs on a dataset (evaluator training from a HumanML3D directory,
//! `semboost eval` runs and reports). Each variant names the file or input and the problem.

use std::path::PathBuf;

use thiserror::Error;

use crate::evaluator::EvaluatorError;
use crate::metrics::MetricsError;
use crate::status_similarity::StatusSimilarityError;

/// Why a dataset evaluation could not run.
#[derive(Debug, Error)]
pub enum EvalError {
    /// Reading the dataset failed.
    #[error(transparent)]
    Dataset(#[from] semboost_motion::dataset::DatasetError),
    /// The evaluator could not be built, loaded, trained or run.
    #[error(transparent)]
    Evaluator(#[from] EvaluatorError),
    /// A metric could not be computed.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    /// TS/HOS/LFS could not be computed.
    #[error(transparent)]
    Status(#[from] StatusSimilarityError),
    /// An output path or directory breaks the output rules (semboost_motion::io).
    #[error(transparent)]
    Output(#[from] semboost_motion::io::OutputError),
    /// Generation (the diffusion checkpoint) failed.
    #[error("generation: {0}")]
    Generation(String),
    /// Feature ⇄ joint conversion failed.
    #[error("{what}: {source}")]
    Features {
        /// Which clip.
        what: String,
        /// The conversion error.
        source: semboost_motion::features::FeatureError,
    },
    /// Two parts that must agree on a width do not.
    #[error("{what}: {got} features, but {expected} are expected ({why})")]
    DimMismatch {
        /// What disagrees.
        what: String,
        /// Width found.
        got: usize,
        /// Width needed.
        expected: usize,
        /// Where the expectation comes from.
        why: String,
    },
    /// Too few clips for the protocol.
    #[error("{what}: {have} usable clips, at least {need} are needed ({why})")]
    TooFewClips {
        /// Which set.
        what: String,
        /// Clips found.
        have: usize,
        /// Clips needed.
        need: usize,
        /// The rule that needs them.
        why: &'static str,
    },
    /// A setting is out of range.
    #[error("{0}")]
    Config(String),
    /// Writing an output failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The caller asked to stop (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

impl EvalError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
