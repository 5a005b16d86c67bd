//! Errors of the Semantic Enhancement module.

/// Bad input to the enhancement: the clip cannot be described.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnhanceError {
    #[error("the clip has no frames")]
    Empty,
    #[error("non-finite joint position at frame {frame}, joint {joint}")]
    NonFiniteJoint { frame: usize, joint: usize },
    #[error("the rotations have {rotations} frames but the joints have {joints}")]
    RotationFrameMismatch { joints: usize, rotations: usize },
    #[error("non-finite or zero rotation at frame {frame}, joint {joint}")]
    BadRotation { frame: usize, joint: usize },
    #[error("invalid enhancement configuration: {0}")]
    Config(String),
    #[error("unknown part {0:?} (expected one of: trajectory, body_direction, head, left_hand, right_hand, left_forearm)")]
    UnknownPart(String),
}
