//! HumanML3D motion features (Guo et al., CVPR 2022, "Generating Diverse and Natural 3D Human
//! Motions from Text", §3 motion representation; reference `motion_representation.ipynb`) and
//! the SemanticBoost 269-dimensional variant (docs/design.md §Motion conventions).

mod body_parts;
mod error;
mod hml263;
mod pose;
mod recover;
mod rot269;
mod soa;
mod table;
mod world_frame;

pub use body_parts::{JointSelectionError, JointSet, FOOT_CONTACT_JOINTS, LOWER_BODY_JOINTS};
pub use error::FeatureError;
pub use hml263::{
    features_263, hml_forward_kinematics, inverse_kinematics, process_file, to_f64,
    uniform_skeleton, ProcessedMotion, MIN_FRAMES,
};
pub use pose::{initial_facing_rotation, offsets_of_pose, Pose64, FORWARD_SMOOTHING_SIGMA};
pub use recover::{
    recover_from_ric, recover_from_ric_batch, recover_from_ric_extended_f64, recover_from_ric_f64,
    recover_from_rot, recover_root_rot_pos, root_rot_pos_f64,
};
pub use rot269::{
    combine_263_and_rotations, features_263_without_rotations, features_269, recover_from_269,
    recover_rotations_269,
};
pub use table::Features;
pub use world_frame::WorldFrame;

/// Width of the HumanML3D feature vector.
pub const FEATURE_DIM_263: usize = 263;
/// Width of the SemanticBoost feature vector with 22 joint rotations.
pub const FEATURE_DIM_269: usize = 269;

/// Block layout of the 263 features (reference README, `constants.json` `feature_layout`).
pub mod layout_263 {
    use std::ops::Range;
    pub const ROOT_ROT_VEL: Range<usize> = 0..1;
    pub const ROOT_LIN_VEL: Range<usize> = 1..3;
    pub const ROOT_Y: Range<usize> = 3..4;
    /// Root-relative positions of joints 1..21, in the frame facing +Z.
    pub const RIC: Range<usize> = 4..67;
    /// 6D IK rotations of joints 1..21 (HumanML3D's two matrix columns).
    pub const ROT6D: Range<usize> = 67..193;
    /// Per-joint velocities of joints 0..21 in the facing frame.
    pub const LOCAL_VEL: Range<usize> = 193..259;
    /// Foot contacts: left ankle, left toe, right ankle, right toe.
    pub const FOOT_CONTACT: Range<usize> = 259..263;
    /// The blocks whose std `cal_mean_variance` averages.
    pub const BLOCKS: [Range<usize>; 7] = [
        ROOT_ROT_VEL,
        ROOT_LIN_VEL,
        ROOT_Y,
        RIC,
        ROT6D,
        LOCAL_VEL,
        FOOT_CONTACT,
    ];
}

/// Block layout of the 269 features: the 263 layout with 22 joint rotations in 6D.
pub mod layout_269 {
    use std::ops::Range;
    pub const ROOT_ROT_VEL: Range<usize> = 0..1;
    pub const ROOT_LIN_VEL: Range<usize> = 1..3;
    pub const ROOT_Y: Range<usize> = 3..4;
    pub const RIC: Range<usize> = 4..67;
    /// 6D rotations (first two matrix rows) of joints 0..21; joint 0 in the world frame.
    pub const ROT6D: Range<usize> = 67..199;
    pub const LOCAL_VEL: Range<usize> = 199..265;
    pub const FOOT_CONTACT: Range<usize> = 265..269;
    pub const BLOCKS: [Range<usize>; 7] = [
        ROOT_ROT_VEL,
        ROOT_LIN_VEL,
        ROOT_Y,
        RIC,
        ROT6D,
        LOCAL_VEL,
        FOOT_CONTACT,
    ];
}

/// Which feature representation a width denotes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Representation {
    /// HumanML3D's 263 features.
    Hml263,
    /// SemanticBoost's 269 features with 22 joint rotations.
    Rot269,
}

impl Representation {
    pub fn from_width(dim: usize) -> Option<Self> {
        match dim {
            FEATURE_DIM_263 => Some(Self::Hml263),
            FEATURE_DIM_269 => Some(Self::Rot269),
            _ => None,
        }
    }

    /// The representation of `dim`-wide features, or the error every caller gives for another
    /// width.
    pub fn of_width(dim: usize) -> Result<Self, FeatureError> {
        Self::from_width(dim).ok_or(FeatureError::WrongWidth {
            found: dim,
            expected: "263 or 269".into(),
        })
    }

    pub fn width(self) -> usize {
        match self {
            Self::Hml263 => FEATURE_DIM_263,
            Self::Rot269 => FEATURE_DIM_269,
        }
    }
}

impl std::str::FromStr for Representation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "263" => Ok(Self::Hml263),
            "269" => Ok(Self::Rot269),
            other => Err(format!("unknown representation {other:?} (263 or 269)")),
        }
    }
}

/// Joints of 263 or 269 features, chosen by the width: [`recover_from_ric`] or
/// [`recover_from_269`].
///
/// # Shapes
/// `features`: (T, 263 | 269) → (T, 22) joints.
pub fn recover_joints(
    features: &crate::features::Features,
) -> Result<Vec<[glam::Vec3; crate::skeleton::JOINTS]>, FeatureError> {
    match Representation::of_width(features.dim)? {
        Representation::Hml263 => recover_from_ric(features),
        Representation::Rot269 => recover_from_269(features),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ops::Range;

    fn contiguous(blocks: &[Range<usize>], dim: usize) -> bool {
        blocks[0].start == 0
            && blocks.windows(2).all(|w| w[0].end == w[1].start)
            && blocks[blocks.len() - 1].end == dim
    }

    #[test]
    fn layouts_tile_the_vectors() {
        assert!(contiguous(&layout_263::BLOCKS, FEATURE_DIM_263));
        assert!(contiguous(&layout_269::BLOCKS, FEATURE_DIM_269));
        assert_eq!(layout_269::ROT6D.len(), 6 * crate::skeleton::JOINTS);
    }
}
