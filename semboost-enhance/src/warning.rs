//! What the caller should know although an enhancement went through.

use crate::part::Part;

/// Something the caller should know although the enhancement went through.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EnhanceWarning {
    /// The clip is shorter than one down-sampled step: the caption is left unchanged.
    ClipTooShort { frames: usize, step: usize },
    /// A part was requested but could not be described, with the reason.
    PartSkipped { part: Part, reason: String },
    /// The head orientation came from positions only (no rotations given): yaw is only visible
    /// through the neck, see [`crate::head`].
    HeadFromPositions,
}

impl std::fmt::Display for EnhanceWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ClipTooShort { frames, step } => write!(
                f,
                "clip of {frames} frames is shorter than one down-sampled step of {step} frames; caption unchanged"
            ),
            Self::PartSkipped { part, reason } => write!(f, "{} skipped: {reason}", part.name()),
            Self::HeadFromPositions => {
                write!(f, "head orientation from positions only (no rotations given)")
            }
        }
    }
}
