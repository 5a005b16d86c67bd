//! Features → joints: ports of HumanML3D's `recover_root_rot_pos`, `recover_from_ric` and
//! `recover_from_rot` (`common/motion_process.py`), unbatched and batched.
//!
//! The root rotation is integrated from the rotation velocities (row `t`'s velocity moves frame
//! `t` to `t + 1`, so frame 0 has angle 0), the root XZ position from the facing-frame
//! velocities rotated back to the world, and the root height is read directly.

use glam::{DQuat, DVec3, Quat, Vec3};

use super::error::FeatureError;
use super::hml263::hml_forward_kinematics;
use super::{layout_263 as layout, FEATURE_DIM_263, FEATURE_DIM_269};
use crate::features::Features;
use crate::quaternion::q64::{cont6d_to_matrix, matrix_to_quat, qinv, qrot, quat_to_matrix};
use crate::skeleton::JOINTS;

/// Width needed to hold the root block and the RIC positions (shared by 263 and 269).
const RIC_END: usize = layout::RIC.end;

/// Root rotations (world → facing, about Y) and root positions per row, in `f64`.
pub fn root_rot_pos_f64(features: &Features) -> (Vec<DQuat>, Vec<DVec3>) {
    let frames = features.frames();
    let mut rots = Vec::with_capacity(frames);
    let mut pos = Vec::with_capacity(frames);
    let (mut angle, mut xz) = (0.0f64, DVec3::ZERO);
    for t in 0..frames {
        let row = features.row(t);
        if t > 0 {
            let prev = features.row(t - 1);
            angle += prev[layout::ROOT_ROT_VEL.start] as f64;
        }
        // The reference builds [cos a, 0, sin a, 0] directly (a is the half angle).
        let q = DQuat::from_xyzw(0.0, angle.sin(), 0.0, angle.cos());
        if t > 0 {
            let prev = features.row(t - 1);
            let v = DVec3::new(
                prev[layout::ROOT_LIN_VEL.start] as f64,
                0.0,
                prev[layout::ROOT_LIN_VEL.start + 1] as f64,
            );
            xz += qrot(qinv(q), v);
        }
        rots.push(q);
        pos.push(DVec3::new(xz.x, row[layout::ROOT_Y.start] as f64, xz.z));
    }
    (rots, pos)
}

/// `recover_root_rot_pos`: root quaternions `[w, 0, y, 0]` and root positions, one per row.
///
/// # Shapes
/// `features`: (T, 263) or (T, 269) → (T) quaternions, (T) positions.
pub fn recover_root_rot_pos(features: &Features) -> Result<(Vec<Quat>, Vec<Vec3>), FeatureError> {
    features.validate(&[FEATURE_DIM_263, FEATURE_DIM_269])?;
    let (rots, pos) = root_rot_pos_f64(features);
    Ok((
        rots.iter().map(|q| q.as_quat()).collect(),
        pos.iter().map(|p| p.as_vec3()).collect(),
    ))
}

/// `recover_from_ric(features, 22)` in `f64`.
pub fn recover_from_ric_f64(features: &Features) -> Vec<[DVec3; JOINTS]> {
    let (rots, pos) = root_rot_pos_f64(features);
    (0..features.frames())
        .map(|t| {
            let row = features.row(t);
            // One matrix per frame instead of a quaternion rotation per joint (same rotation:
            // the root quaternion is unit by construction).
            let inv = quat_to_matrix(qinv(rots[t]));
            let mut pose = [DVec3::ZERO; JOINTS];
            pose[0] = pos[t];
            for (j, slot) in pose.iter_mut().enumerate().skip(1) {
                let k = layout::RIC.start + 3 * (j - 1);
                let local = DVec3::new(row[k] as f64, row[k + 1] as f64, row[k + 2] as f64);
                let p = inv * local;
                *slot = DVec3::new(p.x + pos[t].x, p.y, p.z + pos[t].z);
            }
            pose
        })
        .collect()
}

/// [`recover_from_ric_f64`] with one frame more: the frame the last row's velocities reach.
/// `process_file` turns T joint frames into T − 1 rows, each describing frame t and the step
/// to t + 1, so the last frame survives only in those steps: its root where the root velocity
/// takes it ([`root_rot_pos_f64`]'s rule), the body from the local joint velocities (row t's are
/// `r_rot[t] · (P[t+1] − P[t])`). Exact for features made from joints.
///
/// # Shapes
/// `features`: (T − 1, 263 | 269) → (T, 22) joints.
pub fn recover_from_ric_extended_f64(features: &Features) -> Vec<[DVec3; JOINTS]> {
    let mut poses = recover_from_ric_f64(features);
    let (Some(&last), Some(row)) = (
        poses.last(),
        features.data.chunks_exact(features.dim).last(),
    ) else {
        return poses;
    };
    let rows = features.frames();
    let (rots, _) = root_rot_pos_f64(features);
    let vel_start = match features.dim {
        FEATURE_DIM_269 => super::layout_269::LOCAL_VEL.start,
        _ => layout::LOCAL_VEL.start,
    };
    let back = qinv(rots[rows - 1]);
    let mut next = last;
    for (j, p) in next.iter_mut().enumerate() {
        let k = vel_start + 3 * j;
        *p += qrot(
            back,
            DVec3::new(row[k] as f64, row[k + 1] as f64, row[k + 2] as f64),
        );
    }
    let angle = (rots[rows - 1].y.atan2(rots[rows - 1].w)) + row[layout::ROOT_ROT_VEL.start] as f64;
    let q = DQuat::from_xyzw(0.0, angle.sin(), 0.0, angle.cos());
    let v = DVec3::new(
        row[layout::ROOT_LIN_VEL.start] as f64,
        0.0,
        row[layout::ROOT_LIN_VEL.start + 1] as f64,
    );
    let root = last[0] + qrot(qinv(q), v);
    let shift = DVec3::new(root.x - next[0].x, 0.0, root.z - next[0].z);
    poses.push(next.map(|p| p + shift));
    poses
}

/// `recover_from_ric(features, 22)`: joints from the rotation-invariant positions.
///
/// # Shapes
/// `features`: (T, 263) or (T, 269) → (T, 22) joints.
pub fn recover_from_ric(features: &Features) -> Result<Vec<[Vec3; JOINTS]>, FeatureError> {
    features.validate(&[FEATURE_DIM_263, FEATURE_DIM_269])?;
    debug_assert!(features.dim >= RIC_END);
    Ok(to_f32(&recover_from_ric_f64(features)))
}

/// `recover_from_rot(features, 22, skeleton)`: joints from the 263 IK rotations by HumanML3D's
/// FK with `offsets` (e.g. [`crate::skeleton::TARGET_OFFSETS`]).
///
/// # Shapes
/// `features`: (T, 263) → (T, 22) joints.
pub fn recover_from_rot(
    features: &Features,
    offsets: &[[f32; 3]; JOINTS],
) -> Result<Vec<[Vec3; JOINTS]>, FeatureError> {
    features.validate(&[FEATURE_DIM_263])?;
    let (rots, pos) = root_rot_pos_f64(features);
    let offsets: [DVec3; JOINTS] = offsets.map(|o| DVec3::from_array(o.map(f64::from)));
    let poses = (0..features.frames())
        .map(|t| {
            let row = features.row(t);
            let mut quats = [DQuat::IDENTITY; JOINTS];
            // The reference passes the root through cont6d too; a quaternion is equivalent.
            quats[0] = rots[t];
            for (j, q) in quats.iter_mut().enumerate().skip(1) {
                let k = layout::ROT6D.start + 6 * (j - 1);
                let c: [f64; 6] = std::array::from_fn(|i| row[k + i] as f64);
                *q = matrix_to_quat(cont6d_to_matrix(c));
            }
            hml_forward_kinematics(&quats, pos[t], &offsets)
        })
        .collect::<Vec<_>>();
    Ok(to_f32(&poses))
}

/// Batched [`recover_from_ric`]: `data` of shape (B, T, F) → B clips of (T, 22) joints.
pub fn recover_from_ric_batch(
    shape: &[usize],
    data: &[f32],
) -> Result<Vec<Vec<[Vec3; JOINTS]>>, FeatureError> {
    let &[batch, frames, dim] = shape else {
        return Err(FeatureError::WrongWidth {
            found: shape.len(),
            expected: "a (B, T, F) array".into(),
        });
    };
    if data.len() != batch * frames * dim {
        return Err(FeatureError::WrongWidth {
            found: data.len(),
            expected: format!("{} values", batch * frames * dim),
        });
    }
    data.chunks_exact((frames * dim).max(1))
        .take(batch)
        .map(|clip| {
            recover_from_ric(&Features {
                dim,
                data: clip.to_vec(),
            })
        })
        .collect()
}

pub(crate) fn to_f32(poses: &[[DVec3; JOINTS]]) -> Vec<[Vec3; JOINTS]> {
    poses.iter().map(|f| f.map(|p| p.as_vec3())).collect()
}
