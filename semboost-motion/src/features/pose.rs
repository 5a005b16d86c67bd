//! The per-pose formulas of HumanML3D's `process_file` (`motion_representation.ipynb`,
//! `common/skeleton.py`) that both the reference port ([`super::hml263`]) and its by-coordinate
//! fast path ([`super::soa`]) use: the bones in chain order, a pose's offsets, its facing and the
//! rotation of a raw offset onto a bone.

use glam::{DQuat, DVec3};

use super::error::FeatureError;
use crate::quaternion::q64::qbetween;
use crate::skeleton::{FACE_JOINTS, JOINTS, KINEMATIC_CHAIN, PARENTS, RAW_OFFSETS};

/// Joint positions of one frame in `f64`.
pub type Pose64 = [DVec3; JOINTS];

/// The bones of [`KINEMATIC_CHAIN`] in chain order: (parent, child, first bone of its chain).
pub(super) const BONES: [(usize, usize, bool); JOINTS - 1] = bones_in_chain_order();

const fn bones_in_chain_order() -> [(usize, usize, bool); JOINTS - 1] {
    let mut out = [(0, 0, false); JOINTS - 1];
    let (mut n, mut c) = (0, 0);
    while c < KINEMATIC_CHAIN.len() {
        let chain = KINEMATIC_CHAIN[c];
        let mut i = 1;
        while i < chain.len() {
            out[n] = (chain[i - 1], chain[i], i == 1);
            n += 1;
            i += 1;
        }
        c += 1;
    }
    out
}

/// Standard deviation (frames) of the forward-direction smoothing in the IK.
pub const FORWARD_SMOOTHING_SIGMA: f64 = 20.0;

/// Rotation about Y that turns frame 0's facing (process_file's own `across`, hips right−left)
/// to +Z.
pub fn initial_facing_rotation(pose: &Pose64) -> Result<DQuat, FeatureError> {
    let [r_hip, l_hip, sdr_r, sdr_l] = FACE_JOINTS;
    let across = (pose[r_hip] - pose[l_hip]) + (pose[sdr_r] - pose[sdr_l]);
    let forward = facing_from_across(across, 0)?;
    Ok(qbetween(forward, DVec3::Z))
}

/// `normalize(Y × normalize(across))`.
fn facing_from_across(across: DVec3, frame: usize) -> Result<DVec3, FeatureError> {
    let across = across / across.length();
    let forward = DVec3::Y.cross(across);
    let len = forward.length();
    if len.is_nan() || len <= 0.0 {
        return Err(FeatureError::Degenerate {
            frame,
            reason: "no horizontal facing direction",
        });
    }
    Ok(forward / len)
}

/// `qbetween(raw_offset[child], normalize(bone))` for a unit raw offset: the normalisation of
/// the bone cancels in qbetween's own normalisation, so `[|v| + u·v, u × v]` normalised.
pub(super) fn bone_rotation(child: usize, bone: DVec3) -> DQuat {
    let u = DVec3::from_array(RAW_OFFSETS[child].map(f64::from));
    let axis = u.cross(bone);
    let q = DQuat::from_xyzw(axis.x, axis.y, axis.z, bone.length() + u.dot(bone));
    q * (1.0 / q.length())
}

/// `raw_offset[j] · |p[j] − p[parent]|` (reference `get_offsets_joints`).
pub fn offsets_of_pose(pose: &Pose64) -> [DVec3; JOINTS] {
    std::array::from_fn(|j| {
        if j == 0 {
            DVec3::ZERO
        } else {
            let len = (pose[j] - pose[PARENTS[j] as usize]).length();
            DVec3::from_array(RAW_OFFSETS[j].map(f64::from)) * len
        }
    })
}
