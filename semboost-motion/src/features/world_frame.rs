//! Where a clip's features sit in its world: the transform between the canonical frame the 263
//! / 269 features describe (HumanML3D `process_file`: retargeted, on the floor, frame 0's root
//! at the XZ origin facing +Z) and the frame the clip came in.
//!
//! Why: features forget the clip's place, heading and floor height, so joints recovered from
//! them start at the origin. An edit has to come back where its input was (issue #40), and a
//! controlled motion where its targets are. The root path is also unscaled: `uniform_skeleton`
//! multiplies root positions by the target-over-source leg ratio, so a long-legged clip's
//! features travel less far than the clip did; [`WorldFrame::to_world`] gives the recovered
//! body the clip's root path and the skeleton's proportions.

use glam::{DQuat, DVec3, Vec3};

use super::error::FeatureError;
use super::hml263::to_f64;
use super::recover::recover_from_ric_f64;
use super::rot269::world_turn_269;
use super::soa::{self, ClipSoa};
use super::{Features, FEATURE_DIM_269};
use crate::skeleton::{JOINTS, TARGET_OFFSETS};

/// Canonical → world: `world = facing⁻¹ · canonical + shift` for the root (then divided by
/// `root_scale`), the body kept rigidly about its root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldFrame {
    /// World → canonical rotation (about Y).
    pub facing: DQuat,
    /// World point the canonical origin came from (root XZ of frame 0, floor height in y), in
    /// retargeted units.
    pub shift: DVec3,
    /// `uniform_skeleton`'s root scale (1 for a clip on the target skeleton's legs).
    pub root_scale: f64,
}

impl WorldFrame {
    /// The canonical frame itself.
    pub const CANONICAL: Self = Self {
        facing: DQuat::IDENTITY,
        shift: DVec3::ZERO,
        root_scale: 1.0,
    };

    /// Canonical +Z turned to world heading `yaw` (radians about Y, counter-clockwise seen from
    /// above: yaw π/2 points +Z to +X) and the canonical origin moved to `origin`.
    pub fn placed(yaw: f64, origin: DVec3) -> Self {
        Self {
            facing: DQuat::from_rotation_y(yaw).inverse(),
            shift: origin,
            root_scale: 1.0,
        }
    }

    /// The frame `features_263` / `features_269` put `joints` into (same retargeting, floor and
    /// facing rule).
    pub fn of_clip(joints: &[[Vec3; JOINTS]]) -> Result<Self, FeatureError> {
        let poses = to_f64(joints);
        let Some(first) = poses.first() else {
            return Err(FeatureError::TooFewFrames { frames: 0, min: 1 });
        };
        let target = TARGET_OFFSETS.map(|o| DVec3::from_array(o.map(f64::from)));
        let root_scale = soa::root_scale(first, &target);
        let mut clip = ClipSoa::default();
        soa::retarget(&poses, |f, j| f[j], &TARGET_OFFSETS, &mut clip);
        let (facing, shift) = soa::canonical_transform(&clip)?;
        Ok(Self {
            facing,
            shift,
            root_scale,
        })
    }

    /// The frame joints recovered from `features` are in ([`super::recover_joints`]): the
    /// canonical one for 263, turned to the heading the root slot stores for 269.
    pub fn of_features(features: &Features) -> Result<Self, FeatureError> {
        if features.dim != FEATURE_DIM_269 {
            return Ok(Self::CANONICAL);
        }
        features.validate(&[FEATURE_DIM_269])?;
        let frame0 = recover_from_ric_f64(&Features {
            dim: features.dim,
            data: features.row(0).to_vec(),
        });
        let turn = world_turn_269(features, &frame0[0])?;
        Ok(Self {
            facing: turn.inverse(),
            ..Self::CANONICAL
        })
    }

    /// A canonical point (a root position) in the world.
    pub fn point_to_world(&self, p: DVec3) -> DVec3 {
        (self.facing.inverse() * p + self.shift) / self.root_scale
    }

    /// A world point (a root target) in the canonical frame.
    pub fn point_to_canonical(&self, p: DVec3) -> DVec3 {
        self.facing * (p * self.root_scale - self.shift)
    }

    /// Recovered canonical joints in the world: each frame's root by
    /// [`WorldFrame::point_to_world`], the body turned rigidly about it.
    ///
    /// # Shapes
    /// `canonical`: (T, 22) → (T, 22).
    pub fn to_world(&self, canonical: &[[DVec3; JOINTS]]) -> Vec<[DVec3; JOINTS]> {
        let turn = self.facing.inverse();
        canonical
            .iter()
            .map(|pose| {
                let root = self.point_to_world(pose[0]);
                pose.map(|p| root + turn * (p - pose[0]))
            })
            .collect()
    }

    /// The world heading (radians about Y, as [`WorldFrame::placed`]) of canonical +Z.
    pub fn yaw(&self) -> f64 {
        let z = self.facing.inverse() * DVec3::Z;
        z.x.atan2(z.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{features_263, recover_from_ric_extended_f64};
    use crate::kinematics::forward_kinematics;
    use glam::{EulerRot, Quat};

    /// A clip on a skeleton 10 % larger than the target, turned and moved in the world.
    fn walk_in_world() -> Vec<[Vec3; JOINTS]> {
        let frames = 40;
        let rots: Vec<[Quat; JOINTS]> = (0..frames)
            .map(|t| {
                std::array::from_fn(|j| {
                    let a = 0.2 * t as f32 + 0.5 * j as f32;
                    let turn = if j == 0 { 0.02 * t as f32 } else { 0.0 };
                    Quat::from_euler(EulerRot::YXZ, turn, 0.2 * a.sin(), 0.1 * a.cos())
                })
            })
            .collect();
        let roots: Vec<Vec3> = (0..frames)
            .map(|t| Vec3::new(0.01 * t as f32, 1.0, 0.05 * t as f32))
            .collect();
        let big = TARGET_OFFSETS.map(|o| o.map(|v| 1.1 * v));
        forward_kinematics(&rots, &roots, &big)
            .iter()
            .map(|f| f.map(|p| Quat::from_rotation_y(2.0) * p + Vec3::new(3.0, 0.2, -7.0)))
            .collect()
    }

    #[test]
    fn a_clip_comes_back_where_it_was() {
        let clip = walk_in_world();
        let frame = WorldFrame::of_clip(&clip).unwrap();
        assert!((frame.root_scale - 1.0 / 1.1).abs() < 1e-6);
        let features = features_263(&clip).unwrap();
        let world = frame.to_world(&recover_from_ric_extended_f64(&features));
        assert_eq!(world.len(), clip.len());
        for (w, m) in world.iter().zip(&clip) {
            assert!(
                (w[0] - m[0].as_dvec3()).length() < 1e-5,
                "{:?} {:?}",
                w[0],
                m[0]
            );
        }
    }

    #[test]
    fn placed_frames_turn_and_move() {
        let frame = WorldFrame::placed(std::f64::consts::FRAC_PI_2, DVec3::new(1.0, 0.0, 2.0));
        let p = frame.point_to_world(DVec3::Z);
        assert!((p - DVec3::new(2.0, 0.0, 2.0)).length() < 1e-12);
        assert!((frame.point_to_canonical(p) - DVec3::Z).length() < 1e-12);
        assert!((frame.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
