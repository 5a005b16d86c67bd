//! Rotation augmentation: turn a clip by 0/90/180/270° about +Y through the world origin
//! (SemanticBoost trains on rotated copies so that absolute directions become learnable;
//! docs/design.md §Motion conventions). Positions rotate; of the rotations (SMPL/BVH convention)
//! only the root's world rotation changes, `G0' = R_y · G0`, local rotations stay.

use glam::{Quat, Vec3};

use crate::features::Features;
use crate::features::{layout_269, FeatureError, FEATURE_DIM_269};
use crate::quaternion::q64::{matrix_to_rot6d, rot6d_to_matrix};
use crate::skeleton::JOINTS;

/// A turn about +Y by a multiple of 90° (counter-clockwise seen from above: +Z → +X).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuarterTurn {
    Deg0,
    Deg90,
    Deg180,
    Deg270,
}

impl QuarterTurn {
    pub const ALL: [QuarterTurn; 4] = [
        QuarterTurn::Deg0,
        QuarterTurn::Deg90,
        QuarterTurn::Deg180,
        QuarterTurn::Deg270,
    ];

    pub fn degrees(self) -> u32 {
        match self {
            QuarterTurn::Deg0 => 0,
            QuarterTurn::Deg90 => 90,
            QuarterTurn::Deg180 => 180,
            QuarterTurn::Deg270 => 270,
        }
    }

    /// `Some` for 0, 90, 180 or 270 (other multiples of 90 wrap around).
    pub fn from_degrees(degrees: i32) -> Option<Self> {
        if degrees % 90 != 0 {
            return None;
        }
        Some(Self::ALL[(degrees / 90).rem_euclid(4) as usize])
    }

    /// The rotation as a quaternion.
    pub fn quat(self) -> Quat {
        Quat::from_rotation_y((self.degrees() as f32).to_radians())
    }

    /// Rotates a point exactly (no trigonometric rounding).
    pub fn rotate(self, p: Vec3) -> Vec3 {
        match self {
            QuarterTurn::Deg0 => p,
            QuarterTurn::Deg90 => Vec3::new(p.z, p.y, -p.x),
            QuarterTurn::Deg180 => Vec3::new(-p.x, p.y, -p.z),
            QuarterTurn::Deg270 => Vec3::new(-p.z, p.y, p.x),
        }
    }
}

/// Joint positions turned about +Y through the origin.
pub fn rotate_joints(joints: &[[Vec3; JOINTS]], turn: QuarterTurn) -> Vec<[Vec3; JOINTS]> {
    joints.iter().map(|f| f.map(|p| turn.rotate(p))).collect()
}

/// Joint rotations of the turned clip: the root's world rotation is pre-multiplied.
pub fn rotate_rotations(rotations: &[[Quat; JOINTS]], turn: QuarterTurn) -> Vec<[Quat; JOINTS]> {
    let r = turn.quat();
    rotations
        .iter()
        .map(|f| {
            let mut out = *f;
            out[0] = r * f[0];
            out
        })
        .collect()
}

/// Turns joints and rotations together.
pub fn rotate_clip(
    joints: &[[Vec3; JOINTS]],
    rotations: &[[Quat; JOINTS]],
    turn: QuarterTurn,
) -> (Vec<[Vec3; JOINTS]>, Vec<[Quat; JOINTS]>) {
    (
        rotate_joints(joints, turn),
        rotate_rotations(rotations, turn),
    )
}

/// Turns 269 features directly: every block but the root's world rotation is invariant under a
/// turn about +Y (it is canonicalised), so only the root slot `[67:73]` changes, `G0' = R_y · G0`
/// (the same result as recomputing the features of the turned clip, without the joints).
pub fn rotate_features_269(
    features: &Features,
    turn: QuarterTurn,
) -> Result<Features, FeatureError> {
    if features.dim != FEATURE_DIM_269 {
        return Err(FeatureError::WrongWidth {
            found: features.dim,
            expected: FEATURE_DIM_269.to_string(),
        });
    }
    let r = glam::DMat3::from_quat(turn.quat().as_dquat());
    let mut out = features.clone();
    let root = layout_269::ROT6D.start..layout_269::ROT6D.start + 6;
    for t in 0..out.frames() {
        let slot = &mut out.row_mut(t)[root.clone()];
        let g0 = rot6d_to_matrix(std::array::from_fn(|i| slot[i] as f64));
        if !g0.is_finite() {
            return Err(FeatureError::Degenerate {
                frame: t,
                reason: "root 6D rotation has no direction",
            });
        }
        for (dst, v) in slot.iter_mut().zip(matrix_to_rot6d(r * g0)) {
            *dst = v as f32;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::skeleton::TARGET_OFFSETS;

    #[test]
    fn exact_rotation_matches_quaternion() {
        for turn in QuarterTurn::ALL {
            let p = Vec3::new(0.3, 1.2, -0.7);
            assert!(
                (turn.rotate(p) - turn.quat() * p).length() < 1e-6,
                "{turn:?}"
            );
        }
        assert_eq!(QuarterTurn::Deg90.rotate(Vec3::Z), Vec3::X);
        assert_eq!(QuarterTurn::from_degrees(-90), Some(QuarterTurn::Deg270));
        assert_eq!(QuarterTurn::from_degrees(45), None);
    }

    #[test]
    fn rotated_rotations_give_rotated_joints() {
        let local: [Quat; JOINTS] = std::array::from_fn(|j| Quat::from_rotation_x(0.05 * j as f32));
        let rots = vec![local; 2];
        let root = vec![Vec3::new(0.5, 0.9, 1.0); 2];
        let joints = forward_kinematics(&rots, &root, &TARGET_OFFSETS);
        for turn in QuarterTurn::ALL {
            let (rj, rr) = rotate_clip(&joints, &rots, turn);
            let root_turned: Vec<Vec3> = root.iter().map(|&p| turn.rotate(p)).collect();
            let fk = forward_kinematics(&rr, &root_turned, &TARGET_OFFSETS);
            for (a, b) in fk.iter().flatten().zip(rj.iter().flatten()) {
                assert!((*a - *b).length() < 1e-5);
            }
        }
    }
}
