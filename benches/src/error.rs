//! What can stop a benchmark run.

/// A benchmark could not run: bad options, or the work it times failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{0}")]
    Options(String),
    #[error("{what}: {message}")]
    Failed { what: String, message: String },
    #[error(transparent)]
    Diffusion(#[from] semboost_diffusion::DiffusionError),
    #[error(transparent)]
    Model(#[from] semboost_model::ModelError),
    #[error(transparent)]
    Text(#[from] semboost_model::text::TextError),
}

pub type Result<T> = std::result::Result<T, BenchError>;

/// `.context(…)` on any failing result, naming what was being timed.
pub trait Context<T> {
    fn context(self, what: &str) -> Result<T>;
    fn with_context(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: std::fmt::Display> Context<T> for std::result::Result<T, E> {
    fn context(self, what: &str) -> Result<T> {
        self.map_err(|e| BenchError::Failed {
            what: what.to_string(),
            message: e.to_string(),
        })
    }

    fn with_context(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| BenchError::Failed {
            what: what(),
            message: e.to_string(),
        })
    }
}
