//! The SemanticBoost 269-dimensional representation (docs/design.md §Motion conventions): the 263
//! layout with the 21 IK rotations `[67:193]` replaced by 22 joint rotations `[67:199]` in 6D
//! (first two matrix rows), root first. Joints 1..21 carry their parent-relative rotations; the
//! root slot carries the root's rotation in the *world* frame, so the absolute heading survives
//! the canonicalisation of the other blocks.
//!
//! Recovery (`recover_from_269`) recovers the canonical joints from the position blocks as
//! `recover_from_ric` does, then turns them about Y so that frame 0 faces the stored heading:
//! the canonical hip line (left hip − right hip) of frame 0 is turned onto the horizontal part
//! of `G0 · X`, the world hip line implied by the root slot. This inverts the canonicalisation
//! exactly when the rest hip offsets lie along ±X (the HumanML3D raw offsets that our FK and
//! BVH use). The frame-0 root is at the XZ origin, as in the 263 recovery.

use glam::{DMat3, DQuat, DVec3, Quat, Vec3};

use super::error::FeatureError;
use super::hml263;
use super::recover::{recover_from_ric_f64, to_f32};
use super::{layout_263 as l263, layout_269 as l269, FEATURE_DIM_263, FEATURE_DIM_269};
use crate::features::Features;
use crate::quaternion::q64::{matrix_to_quat, rot6d_to_matrix};
use crate::skeleton::{joint, JOINTS};

/// Smallest horizontal length of a direction that still defines a heading.
const MIN_HEADING_LEN: f64 = 1e-6;

/// Largest deviation of a given rotation from unit length before it is called invalid.
const MAX_QUAT_NORM_ERROR: f32 = 1e-2;

/// 269 features of a clip from its joints (T, 22, 3) and joint rotations (T, 22, 4) (local,
/// root in the world frame). T frames give T − 1 rows.
pub fn features_269(
    joints: &[[Vec3; JOINTS]],
    rotations: &[[Quat; JOINTS]],
) -> Result<Features, FeatureError> {
    check_rotations(rotations, joints.len())?;
    // The 263 blocks straight into the 269 layout, without HumanML3D's IK block (which the
    // rotations replace): the same numbers as `combine_263_and_rotations(features_263(..))`.
    let mut out = hml263::features_without_ik::<FEATURE_DIM_269>(joints)?;
    for (dst, frame) in out.data.chunks_exact_mut(FEATURE_DIM_269).zip(rotations) {
        write_rotations(dst, frame);
    }
    Ok(out)
}

/// Replaces the IK block of 263 features with the 22 rows-6D joint rotations of the same
/// frames (`rotations` needs at least as many frames as `f263` has rows).
pub fn combine_263_and_rotations(f263: &Features, rotations: &[[Quat; JOINTS]]) -> Features {
    let rows = f263.frames().min(rotations.len());
    let mut out = Features::zeros(rows, FEATURE_DIM_269);
    for (t, frame) in rotations.iter().enumerate().take(rows) {
        let src = f263.row(t);
        let dst = out.row_mut(t);
        dst[..l263::ROT6D.start].copy_from_slice(&src[..l263::ROT6D.start]);
        write_rotations(dst, frame);
        dst[l269::LOCAL_VEL].copy_from_slice(&src[l263::LOCAL_VEL]);
        dst[l269::FOOT_CONTACT].copy_from_slice(&src[l263::FOOT_CONTACT]);
    }
    out
}

/// The rows-6D block of one 269 row from a frame's joint rotations: the first two rows of
/// `quat_to_matrix(q)` (pytorch3d's formula, which divides by `|q|²`, so no normalisation
/// first). Component arrays per frame, so the divisions and products vectorise.
fn write_rotations(row: &mut [f32], frame: &[Quat; JOINTS]) {
    let q: [DQuat; JOINTS] = frame.map(|q| q.as_dquat());
    let (r, i, j, k) = (
        q.map(|q| q.w),
        q.map(|q| q.x),
        q.map(|q| q.y),
        q.map(|q| q.z),
    );
    let mut two_s = [0.0; JOINTS];
    for n in 0..JOINTS {
        two_s[n] = 2.0 / (r[n] * r[n] + i[n] * i[n] + j[n] * j[n] + k[n] * k[n]);
    }
    let dst = &mut row[l269::ROT6D];
    for n in 0..JOINTS {
        let (r, i, j, k, s) = (r[n], i[n], j[n], k[n], two_s[n]);
        let d6 = [
            1.0 - s * (j * j + k * k),
            s * (i * j - k * r),
            s * (i * k + j * r),
            s * (i * j + k * r),
            1.0 - s * (i * i + k * k),
            s * (j * k - i * r),
        ];
        for (slot, v) in dst[6 * n..6 * n + 6].iter_mut().zip(d6) {
            *slot = v as f32;
        }
    }
}

fn check_rotations(rotations: &[[Quat; JOINTS]], frames: usize) -> Result<(), FeatureError> {
    if rotations.len() != frames {
        return Err(FeatureError::FrameCountMismatch {
            what: "rotations",
            found: rotations.len(),
            expected: frames,
        });
    }
    for (t, f) in rotations.iter().enumerate() {
        if !f.iter().all(|q| q.is_finite()) {
            return Err(FeatureError::NonFinite { frame: t });
        }
        // |q| outside 1 ± tolerance, compared as squares (no square root per quaternion).
        let (lo, hi) = (
            (1.0 - MAX_QUAT_NORM_ERROR) * (1.0 - MAX_QUAT_NORM_ERROR),
            (1.0 + MAX_QUAT_NORM_ERROR) * (1.0 + MAX_QUAT_NORM_ERROR),
        );
        if f.iter().any(|q| !(lo..=hi).contains(&q.length_squared())) {
            return Err(FeatureError::Degenerate {
                frame: t,
                reason: "rotation is not a unit quaternion",
            });
        }
    }
    Ok(())
}

/// The 263 features contained in 269 features (the rotation block is replaced by zeros: the
/// 263 IK rotations cannot be derived without the joints).
pub fn features_263_without_rotations(f269: &Features) -> Features {
    let mut out = Features::zeros(f269.frames(), FEATURE_DIM_263);
    for t in 0..f269.frames() {
        let (src, dst) = (f269.row(t), out.row_mut(t));
        dst[..l263::ROT6D.start].copy_from_slice(&src[..l269::ROT6D.start]);
        dst[l263::LOCAL_VEL].copy_from_slice(&src[l269::LOCAL_VEL]);
        dst[l263::FOOT_CONTACT].copy_from_slice(&src[l269::FOOT_CONTACT]);
    }
    out
}

/// Joint rotation matrices of row `t` (joint 0 in the world frame).
fn rotation_matrix(features: &Features, t: usize, j: usize) -> DMat3 {
    let k = l269::ROT6D.start + 6 * j;
    let row = features.row(t);
    rot6d_to_matrix(std::array::from_fn(|i| row[k + i] as f64))
}

/// Joints (T, 22) of 269 features in the world heading stored in the root slot.
///
/// # Shapes
/// `features`: (T, 269) → (T, 22) joints.
pub fn recover_from_269(features: &Features) -> Result<Vec<[Vec3; JOINTS]>, FeatureError> {
    features.validate(&[FEATURE_DIM_269])?;
    let canonical = recover_from_ric_f64(features);
    let turn = world_turn_269(features, &canonical[0])?;
    Ok(to_f32(
        &canonical
            .iter()
            .map(|f| f.map(|p| turn * p))
            .collect::<Vec<_>>(),
    ))
}

/// The turn about Y from the canonical frame of 269 `features` to the world heading their root
/// slot stores (`canonical0`: frame 0 recovered by `recover_from_ric`).
pub(super) fn world_turn_269(
    features: &Features,
    canonical0: &[DVec3; JOINTS],
) -> Result<DQuat, FeatureError> {
    let root0 = rotation_matrix(features, 0, 0);
    if !root0.is_finite() {
        return Err(FeatureError::Degenerate {
            frame: 0,
            reason: "root 6D rotation has no direction",
        });
    }
    Ok(heading_turn(canonical0, root0))
}

/// Joint rotations (T, 22) stored in 269 features (local; root in the world frame).
pub fn recover_rotations_269(features: &Features) -> Result<Vec<[Quat; JOINTS]>, FeatureError> {
    features.validate(&[FEATURE_DIM_269])?;
    let mut out = Vec::with_capacity(features.frames());
    for t in 0..features.frames() {
        let mut frame = [Quat::IDENTITY; JOINTS];
        for (j, q) in frame.iter_mut().enumerate() {
            let m = rotation_matrix(features, t, j);
            if !m.is_finite() {
                return Err(FeatureError::Degenerate {
                    frame: t,
                    reason: "6D rotation has no direction",
                });
            }
            *q = matrix_to_quat(m).as_quat();
        }
        out.push(frame);
    }
    Ok(out)
}

/// The rotation about Y taking the canonical frame-0 hip line onto the world hip line `G0 · X`.
fn heading_turn(canonical0: &[DVec3; JOINTS], root_world: DMat3) -> DQuat {
    let horizontal = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
    let canon = horizontal(canonical0[joint::LEFT_HIP] - canonical0[joint::RIGHT_HIP]);
    let world = horizontal(root_world * DVec3::X);
    if canon.length() < MIN_HEADING_LEN || world.length() < MIN_HEADING_LEN {
        // Hips vertical (lying on the side): fall back to the root's forward axis vs +Z, the
        // canonical facing by construction.
        let fwd = horizontal(root_world * DVec3::Z);
        if fwd.length() < MIN_HEADING_LEN {
            return DQuat::IDENTITY;
        }
        return yaw_between(DVec3::Z, fwd);
    }
    yaw_between(canon, world)
}

/// Rotation about +Y taking horizontal direction `from` to horizontal direction `to`.
fn yaw_between(from: DVec3, to: DVec3) -> DQuat {
    let angle = to.x.atan2(to.z) - from.x.atan2(from.z);
    DQuat::from_rotation_y(angle)
}

#[cfg(test)]
mod tests {
    use super::super::features_263;
    use super::*;

    #[test]
    fn yaw_between_maps_directions() {
        let q = yaw_between(DVec3::Z, DVec3::X);
        assert!((q * DVec3::Z - DVec3::X).length() < 1e-12);
    }

    /// 269 features skip HumanML3D's IK, so they check its undefined case (a bone exactly
    /// opposite to its rest direction) directly: same error and frame as the 263 path.
    #[test]
    fn opposite_bone_is_the_same_error_as_in_263() {
        use crate::kinematics::forward_kinematics;
        use crate::skeleton::TARGET_OFFSETS;
        let frames = 10;
        let rots = vec![[Quat::IDENTITY; JOINTS]; frames];
        let roots: Vec<Vec3> = (0..frames)
            .map(|t| Vec3::new(0.0, 0.95, 0.03 * t as f32))
            .collect();
        let mut joints = forward_kinematics(&rots, &roots, &TARGET_OFFSETS);
        assert!(features_269(&joints, &rots).is_ok());
        // Knee straight above the hip: the rest direction of the shin's parent bone is −Y.
        joints[3][joint::LEFT_KNEE] = joints[3][joint::LEFT_HIP] + Vec3::new(0.0, 0.4, 0.0);
        let frame_of = |r: Result<Features, FeatureError>| match r {
            Err(FeatureError::Degenerate { frame, .. }) => Some(frame),
            _ => None,
        };
        assert_eq!(frame_of(features_263(&joints)), Some(3));
        assert_eq!(frame_of(features_269(&joints, &rots)), Some(3));
    }

    /// `features_269` builds the 269 rows directly; they are the 263 rows with the rotations
    /// spliced in, bit for bit.
    #[test]
    fn direct_269_equals_combined_263() {
        use crate::kinematics::forward_kinematics;
        use crate::skeleton::TARGET_OFFSETS;
        let frames = 30;
        let rots: Vec<[Quat; JOINTS]> = (0..frames)
            .map(|t| {
                std::array::from_fn(|j| {
                    let a = 0.1 * t as f32 + 0.3 * j as f32;
                    Quat::from_euler(glam::EulerRot::YXZ, a.sin(), 0.2 * a.cos(), 0.1)
                })
            })
            .collect();
        let roots: Vec<Vec3> = (0..frames)
            .map(|t| Vec3::new(0.01 * t as f32, 0.95, 0.04 * t as f32))
            .collect();
        let joints = forward_kinematics(&rots, &roots, &TARGET_OFFSETS);
        let combined = combine_263_and_rotations(&features_263(&joints).unwrap(), &rots);
        assert_eq!(features_269(&joints, &rots).unwrap(), combined);
    }

    #[test]
    fn wrong_width_is_an_error() {
        let f = Features::zeros(3, FEATURE_DIM_263);
        assert!(matches!(
            recover_from_269(&f),
            Err(FeatureError::WrongWidth { .. })
        ));
    }
}
