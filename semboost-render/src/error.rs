//! What can go wrong when a motion is drawn or encoded.

use std::path::PathBuf;

/// A rendering or export failure; the message names the option or frame at fault.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An option or a motion outside what can be drawn (`--size`, a NaN joint, no frames …).
    #[error("{0}")]
    Invalid(String),
    #[error("GIF encoding failed: {0}")]
    Gif(#[from] gif::EncodingError),
    #[error("PNG encoding failed: {0}")]
    Png(#[from] image::ImageError),
    /// The motion cannot become the asked format (a BVH fit, an `.npy` writer).
    #[error("{0}")]
    Motion(String),
    /// An output path that cannot be written (missing folder, a folder, given twice …).
    #[error(transparent)]
    Output(#[from] semboost_motion::io::OutputError),
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl RenderError {
    pub(crate) fn invalid(message: String) -> Self {
        Self::Invalid(message)
    }
}
