//! Errors of the feature pipeline.

/// Why a motion cannot be turned into features or back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeatureError {
    #[error("motion has {frames} frame(s); at least {min} are needed")]
    TooFewFrames { frames: usize, min: usize },
    #[error("non-finite value at frame {frame}")]
    NonFinite { frame: usize },
    #[error("features have width {found}, expected {expected}")]
    WrongWidth { found: usize, expected: String },
    #[error("{what}: {found} frames, expected {expected}")]
    FrameCountMismatch {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("degenerate pose at frame {frame}: {reason}")]
    Degenerate { frame: usize, reason: &'static str },
}
