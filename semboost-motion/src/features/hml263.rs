//! Joints → 263 features: a port of HumanML3D's `process_file` (`motion_representation.ipynb`)
//! with `common/skeleton.py`'s IK/FK, quirks included (reference README §Semantics):
//!
//! * the IK unpacks `face_joint_indx = [r_hip, l_hip, r_shoulder, l_shoulder]` as
//!   `l_hip, r_hip, …`, so its hip term is reversed compared with `process_file`'s own facing;
//! * the IK forces the root rotation of frame 0 to identity, so feature row 0's rotation
//!   velocity carries the whole offset between the smoothed heading and +Z;
//! * `qbetween` always returns `w ≥ 0`, so the root quaternion flips hemisphere when the heading
//!   passes "facing −Z" and the `arcsin` rotation velocity takes the wrong sign for one row.
//!
//! Arithmetic is `f64` throughout (the reference mixes numpy float64 and torch float32; the
//! reference README's tolerances were measured against a float64 port). Row `t` of the output
//! describes frames `t` and `t + 1`.

use glam::{DQuat, DVec3, Vec3};

use super::error::FeatureError;
use super::pose::{bone_rotation, Pose64, BONES, FORWARD_SMOOTHING_SIGMA};
use super::soa::{self, ClipSoa, Scratch};
use super::FEATURE_DIM_263;
use crate::features::Features;
use crate::quaternion::q64::{qbetween, qinv, qmul, qrot};
use crate::skeleton::{FACE_JOINTS, FEET_THRESHOLD, JOINTS, KINEMATIC_CHAIN, TARGET_OFFSETS};
use crate::smoothing::{gaussian_filter1d_with_kernel, gaussian_kernel};

/// Fewest frames that give at least one feature row.
pub const MIN_FRAMES: usize = 2;

/// `process_file` outputs, including the intermediates the golden tests check.
#[derive(Debug, Clone)]
pub struct ProcessedMotion {
    /// Joints after retargeting onto the target skeleton (before floor and facing).
    pub uniform_positions: Vec<Pose64>,
    /// Lowest joint height after retargeting (subtracted from every y).
    pub floor_height: f64,
    /// Joints on the floor, frame-0 root at the XZ origin, frame 0 facing +Z.
    pub global_positions: Vec<Pose64>,
    /// IK quaternions (smoothed forward) of `global_positions`; root slot = world→facing.
    pub ik_quats: Vec<[DQuat; JOINTS]>,
    /// (T − 1, 263).
    pub features: Features,
}

/// 263 features of a clip with the reference foot threshold (the fast path of
/// [`process_file`]: same numbers, no intermediates kept).
pub fn features_263(joints: &[[Vec3; JOINTS]]) -> Result<Features, FeatureError> {
    validate_f32(joints)?;
    // The output first, the temporaries after it: freeing them then leaves only a small free
    // block at the top of the heap, which the allocator keeps instead of returning it to the
    // OS and faulting the pages in again on the next clip.
    let mut features = Features::zeros(joints.len() - 1, FEATURE_DIM_263);
    soa::with_scratch(joints.len(), |scratch| {
        soa::retarget(
            joints,
            |f, j| f[j].as_dvec3(),
            &TARGET_OFFSETS,
            &mut scratch.clip,
        );
        soa::canonicalize(&mut scratch.clip)?;
        assemble_features::<FEATURE_DIM_263>(&mut features, scratch, FEET_THRESHOLD as f64, true)
    })?;
    Ok(features)
}

/// The non-rotation blocks of the 263 features (root, positions, velocities, contacts) in
/// rows of width `DIM` (the 269 layout: rotations left at zero for the caller).
pub(super) fn features_without_ik<const DIM: usize>(
    joints: &[[Vec3; JOINTS]],
) -> Result<Features, FeatureError> {
    validate_f32(joints)?;
    let mut features = Features::zeros(joints.len() - 1, DIM);
    soa::with_scratch(joints.len(), |scratch| {
        let joint = |f: &[Vec3; JOINTS], j: usize| f[j].as_dvec3();
        soa::retarget(joints, joint, &TARGET_OFFSETS, &mut scratch.clip);
        soa::canonicalize(&mut scratch.clip)?;
        assemble_features::<DIM>(&mut features, scratch, FEET_THRESHOLD as f64, false)
    })?;
    Ok(features)
}

/// Every feature block of `global` (canonical positions) into `features`, then the reference's
/// undefined cases as errors instead of NaN features.
fn assemble_features<const DIM: usize>(
    features: &mut Features,
    scratch: &mut Scratch,
    feet_thre: f64,
    ik_block: bool,
) -> Result<(), FeatureError> {
    soa::assemble::<DIM>(features, scratch, feet_thre, ik_block)?;
    // A bone exactly opposite to its rest direction makes qbetween undefined (NaN in the
    // reference too): report it instead of returning NaN features. Without the IK block the
    // bones are checked directly.
    // (A branch-free pass first: it vectorises; the position is searched only on failure.)
    let nan_row = (!all_finite(features.data.iter().copied()))
        .then(|| features.data.iter().position(|v| !v.is_finite()))
        .flatten()
        .map(|i| i / DIM);
    let bone_row = (!ik_block)
        .then(|| soa::first_degenerate_bone_row(scratch, features.frames()))
        .flatten();
    match nan_row.into_iter().chain(bone_row).min() {
        Some(frame) => Err(FeatureError::Degenerate {
            frame,
            reason: "a bone points exactly opposite to its rest direction",
        }),
        None => Ok(()),
    }
}

/// Converts f32 joints to f64.
pub fn to_f64(joints: &[[Vec3; JOINTS]]) -> Vec<Pose64> {
    joints.iter().map(|f| f.map(|p| p.as_dvec3())).collect()
}

/// The reference `process_file(positions, feet_thre)`.
pub fn process_file(positions: &[Pose64], feet_thre: f64) -> Result<ProcessedMotion, FeatureError> {
    validate(positions)?;
    let mut features = Features::zeros(positions.len() - 1, FEATURE_DIM_263);
    let mut scratch = Scratch::default();
    soa::retarget(positions, |f, j| f[j], &TARGET_OFFSETS, &mut scratch.clip);
    let uniform_positions = scratch.clip.to_poses();
    let floor_height = soa::canonicalize(&mut scratch.clip)?;
    let global_positions = scratch.clip.to_poses();
    let ik_quats = inverse_kinematics(&global_positions, true)?;
    assemble_features::<FEATURE_DIM_263>(&mut features, &mut scratch, feet_thre, true)?;
    Ok(ProcessedMotion {
        uniform_positions,
        floor_height,
        global_positions,
        ik_quats,
        features,
    })
}

fn validate(positions: &[Pose64]) -> Result<(), FeatureError> {
    if positions.len() < MIN_FRAMES {
        return Err(FeatureError::TooFewFrames {
            frames: positions.len(),
            min: MIN_FRAMES,
        });
    }
    if let Some(frame) = positions
        .iter()
        .position(|f| !f.iter().all(|p| p.is_finite()))
    {
        return Err(FeatureError::NonFinite { frame });
    }
    Ok(())
}

/// Whether no value is NaN or infinite. Branch-free and on the bit patterns, so it vectorises:
/// an all-ones exponent (Inf, NaN) plus one exponent step carries into the (cleared) sign bit.
fn all_finite(values: impl IntoIterator<Item = f32>) -> bool {
    const EXPONENT: u32 = 0x7f80_0000;
    const EXPONENT_STEP: u32 = 0x0080_0000;
    let carry = values.into_iter().fold(0u32, |acc, v| {
        acc | ((v.to_bits() & EXPONENT) + EXPONENT_STEP)
    });
    carry & 0x8000_0000 == 0
}

fn validate_f32(joints: &[[Vec3; JOINTS]]) -> Result<(), FeatureError> {
    if joints.len() < MIN_FRAMES {
        return Err(FeatureError::TooFewFrames {
            frames: joints.len(),
            min: MIN_FRAMES,
        });
    }
    if let Some(frame) = joints
        .iter()
        .position(|f| !all_finite(f.iter().flat_map(|p| p.to_array())))
    {
        return Err(FeatureError::NonFinite { frame });
    }
    Ok(())
}

/// Retargets onto `target`: IK on the source, FK with the target offsets, root scaled by the
/// ratio of the leg lengths (reference `uniform_skeleton`).
pub fn uniform_skeleton(
    positions: &[Pose64],
    target: &[[f32; 3]; JOINTS],
) -> Result<Vec<Pose64>, FeatureError> {
    if positions.is_empty() {
        return Ok(Vec::new());
    }
    let mut clip = ClipSoa::default();
    soa::retarget(positions, |f, j| f[j], target, &mut clip);
    Ok(clip.to_poses())
}

/// HumanML3D IK (`Skeleton.inverse_kinematics_np`): per frame, the root rotation turns the
/// (optionally smoothed) facing to +Z, and each chain joint's quaternion rotates the raw offset
/// of the bone ending at it onto that bone, relative to the chain's accumulated rotation (which
/// starts at the root rotation, also for the arm chains hanging from the spine).
pub fn inverse_kinematics(
    joints: &[Pose64],
    smooth_forward: bool,
) -> Result<Vec<[DQuat; JOINTS]>, FeatureError> {
    let ik = FrameIk::new(joints, smooth_forward);
    (0..joints.len()).map(|t| ik.frame(t)).collect()
}

/// The IK of [`inverse_kinematics`], one frame at a time (the facing directions need the whole
/// clip for the smoothing; the joint quaternions of a frame need only that frame).
struct FrameIk<'a> {
    joints: &'a [Pose64],
    forward: Vec<DVec3>,
}

impl<'a> FrameIk<'a> {
    fn new(joints: &'a [Pose64], smooth_forward: bool) -> Self {
        // The reference unpacks face_joint_indx [r_hip, l_hip, r_sdr, l_sdr] as l_hip, r_hip, ...:
        let [l_hip, r_hip, sdr_r, sdr_l] = FACE_JOINTS;
        let mut forward: Vec<DVec3> = joints
            .iter()
            .map(|p| {
                let across = (p[r_hip] - p[l_hip]) + (p[sdr_r] - p[sdr_l]);
                DVec3::Y.cross(across / across.length())
            })
            .collect();
        if smooth_forward {
            thread_local! {
                static KERNEL: Vec<f64> = gaussian_kernel(FORWARD_SMOOTHING_SIGMA);
            }
            forward = KERNEL.with(|k| gaussian_filter1d_with_kernel(&forward, k));
        }
        Self { joints, forward }
    }

    fn frame(&self, t: usize) -> Result<[DQuat; JOINTS], FeatureError> {
        let fwd = self.forward[t] / self.forward[t].length();
        if !fwd.is_finite() {
            return Err(FeatureError::Degenerate {
                frame: t,
                reason: "no facing direction",
            });
        }
        let root = if t == 0 {
            DQuat::IDENTITY
        } else {
            qbetween(fwd, DVec3::Z)
        };
        let pose = &self.joints[t];
        let mut quats = [DQuat::IDENTITY; JOINTS];
        quats[0] = root;
        // The reference accumulates R = R · R_loc = R · R⁻¹ · rot_u_v along each chain, i.e.
        // R = rot_u_v of the previous bone (exact for unit quaternions); using it directly
        // avoids a dependent multiplication per bone. Every chain starts again from the root.
        let mut r = root;
        for &(parent, child, chain_start) in &BONES {
            if chain_start {
                r = root;
            }
            let rot_u_v = bone_rotation(child, pose[child] - pose[parent]);
            quats[child] = qmul(qinv(r), rot_u_v);
            r = rot_u_v;
        }
        Ok(quats)
    }
}

/// HumanML3D FK (`Skeleton.forward_kinematics_np`) of one frame: each chain starts from the root
/// quaternion, accumulates the chain's quaternions and places `qrot(R, offset)` from the parent.
pub fn hml_forward_kinematics(
    quats: &[DQuat; JOINTS],
    root: DVec3,
    offsets: &[DVec3; JOINTS],
) -> Pose64 {
    let mut pose = [DVec3::ZERO; JOINTS];
    pose[0] = root;
    for chain in KINEMATIC_CHAIN {
        let mut r = quats[0];
        for pair in chain.windows(2) {
            let (parent, child) = (pair[0], pair[1]);
            r = qmul(r, quats[child]);
            pose[child] = qrot(r, offsets[child]) + pose[parent];
        }
    }
    pose
}
