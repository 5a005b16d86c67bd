//! BVH of a feature motion, picking the rotations the representation carries.
//!
//! 269 features (SemanticBoost's `smr`, docs/design.md §Motion conventions) hold every joint's own
//! rotation (local, root in the world frame): they are written as they are on the T2M target
//! skeleton, with the recovered root trajectory — the model's rotations, not a fit. (The
//! reference's `recover_pose_from_smr` drives SMPL the same way: the 6D block as joint
//! rotations, the recovered root as translation.) 263 features hold HumanML3D's bone-ending IK
//! block, which is not a joint rotation, so the joints are recovered and rotations fitted to
//! them ([`bvh_from_joints`]).

use super::export::{bvh_from_joints, bvh_from_rotations, ExportUnits};
use super::Bvh;
use crate::features::{
    recover_from_269, recover_from_ric, recover_rotations_269, FeatureError, Features,
    Representation,
};
use crate::skeleton::TARGET_OFFSETS;

/// A BVH of `features` (263 or 269 wide) at `fps`.
///
/// # Shapes
/// `features`: (T, 263 | 269) → T frames.
pub fn bvh_from_features(
    features: &Features,
    fps: f32,
    units: ExportUnits,
) -> Result<Bvh, FeatureError> {
    match Representation::of_width(features.dim)? {
        Representation::Rot269 => {
            let joints = recover_from_269(features)?;
            let rotations = recover_rotations_269(features)?;
            let root: Vec<_> = joints.iter().map(|frame| frame[0]).collect();
            Ok(bvh_from_rotations(
                &rotations,
                &root,
                &TARGET_OFFSETS,
                fps,
                units,
            ))
        }
        Representation::Hml263 => Ok(bvh_from_joints(&recover_from_ric(features)?, fps, units)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::features_269;
    use crate::kinematics::forward_kinematics;
    use glam::{Quat, Vec3};

    #[test]
    fn a_269_motion_is_written_with_its_own_rotations() {
        // A body on the target skeleton turning about Y and bending the left knee.
        let frames = 12;
        let rotations: Vec<[Quat; 22]> = (0..frames)
            .map(|t| {
                let mut r = [Quat::IDENTITY; 22];
                r[0] = Quat::from_rotation_y(0.1 * t as f32);
                r[4] = Quat::from_rotation_x(0.05 * t as f32);
                r
            })
            .collect();
        let root: Vec<Vec3> = (0..frames)
            .map(|t| Vec3::new(0.0, 0.95, 0.02 * t as f32))
            .collect();
        let joints = forward_kinematics(&rotations, &root, &TARGET_OFFSETS);
        let features = features_269(&joints, &rotations).unwrap();
        let bvh = bvh_from_features(&features, 20.0, ExportUnits::Metres).unwrap();
        assert_eq!(bvh.frames(), features.frames());
        // The left knee's ZXY Euler channels are those of the rotation the motion was made with
        // (an IK fit to the joints would not reproduce a bent knee's exact twist-free angles).
        let knee = bvh
            .joint_index("left_knee")
            .expect("left_knee in the hierarchy");
        let channel = 6 + 3 * (knee - 1);
        let want = crate::bvh::quat_to_euler_zxy(rotations[5][4]);
        for (got, want) in bvh.frame(5)[channel..channel + 3].iter().zip(want) {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
    }

    #[test]
    fn other_widths_are_errors() {
        let features = Features::zeros(3, 100);
        assert!(matches!(
            bvh_from_features(&features, 20.0, ExportUnits::Metres),
            Err(FeatureError::WrongWidth { found: 100, .. })
        ));
    }
}
