//! BVH → HumanML3D joints (T,22,3, metres, 20 fps) and joint rotations (T,22,4, docs/design.md
//! convention) for rigs with the 22-joint topology under common names (extra joints in between,
//! e.g. CMU's `LHipJoint`, are allowed and folded into the bones).
//!
//! Steps: map names ([`super::names`]), check that each mapped joint descends from its mapped
//! parent, resample the local channels to the target rate (slerp / lerp), run the file's forward
//! kinematics (position channels are a joint's whole translation — the root's world position —
//! and its OFFSET only the rest pose), scale to metres (given, or detected from the leg length), and fit rotations on the
//! T2M rest pose with each joint's own twist taken from the file.

use crate::limits::MAX_MOTION_FRAMES;
use glam::{Quat, Vec3};

use super::error::{BvhError, BvhProblem};
use super::euler::euler_to_quat;
use super::fit::fit_local_rotations;
use super::names::{map_joints, NameMap};
use super::{Bvh, Channel};
use crate::skeleton::{children, target_bone_length, JOINTS, JOINT_NAMES, PARENTS, RAW_OFFSETS};

/// Candidate file units, in metres per unit: metres, centimetres, millimetres, inches.
const UNIT_CANDIDATES: [f32; 4] = [1.0, 0.01, 0.001, 0.0254];
/// Frame times within this many seconds of the target rate's are not resampled.
const SAME_RATE_TOLERANCE_S: f64 = 1e-6;

/// How to import.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    pub names: NameMap,
    /// Metres per file unit; `None` detects it from the leg length.
    pub scale: Option<f32>,
    /// Output frame rate.
    pub fps: f32,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            names: NameMap::default(),
            scale: None,
            fps: crate::skeleton::FPS,
        }
    }
}

/// An imported motion.
#[derive(Debug, Clone)]
pub struct ImportedMotion {
    /// Joint positions (T,22), metres.
    pub joints: Vec<[Vec3; JOINTS]>,
    /// Local rotations (T,22) on the T2M rest pose, root in the world frame.
    pub rotations: Vec<[Quat; JOINTS]>,
    /// Index of the BVH joint used for each HumanML3D joint.
    pub mapping: [usize; JOINTS],
    /// Metres per file unit that were applied.
    pub scale: f32,
    pub source_fps: f64,
    pub source_frames: usize,
}

/// Shortest and longest frame time accepted (10 kHz capture to one pose per 10 s).
const MIN_FRAME_TIME_S: f64 = 1e-4;
const MAX_FRAME_TIME_S: f64 = 10.0;

/// Imports a parsed BVH.
pub fn import_bvh(bvh: &Bvh, options: &ImportOptions) -> Result<ImportedMotion, BvhError> {
    if bvh.frames() == 0 {
        return Err(BvhError::new(BvhProblem::NoFrames));
    }
    if !(MIN_FRAME_TIME_S..=MAX_FRAME_TIME_S).contains(&bvh.frame_time) {
        return Err(BvhError::new(BvhProblem::FrameTime(bvh.frame_time)));
    }
    let resampled = resampled_count(bvh.frames(), bvh.frame_time, options.fps as f64);
    if resampled > MAX_MOTION_FRAMES {
        return Err(BvhError::new(BvhProblem::TooManyFrames {
            frames: resampled,
            max: MAX_MOTION_FRAMES,
        }));
    }
    let names: Vec<String> = bvh.joints.iter().map(|j| j.name.clone()).collect();
    let mapping = map_joints(&names, &options.names)?;
    check_topology(bvh, &mapping)?;
    let rest = rest_positions(bvh);
    let scale = match options.scale {
        Some(s) if s.is_finite() && s > 0.0 => s,
        Some(s) => {
            return Err(BvhError::new(BvhProblem::Topology {
                joint: "root".into(),
                problem: format!("invalid scale {s}"),
            }))
        }
        None => detect_scale(&rest, &mapping),
    };
    let corrections = rest_corrections(&rest, &mapping);
    let local = local_frames(bvh);
    let local = resample(&local, bvh.frame_time, options.fps as f64);
    let mut joints = Vec::with_capacity(local.len());
    let mut rotations = Vec::with_capacity(local.len());
    for frame in &local {
        let (pos, rot) = forward(bvh, frame);
        let p: [Vec3; JOINTS] = std::array::from_fn(|j| pos[mapping[j]] * scale);
        let guess: [Quat; JOINTS] = std::array::from_fn(|j| rot[mapping[j]] * corrections[j]);
        rotations.push(fit_local_rotations(&p, Some(&guess)));
        joints.push(p);
    }
    Ok(ImportedMotion {
        joints,
        rotations,
        mapping,
        scale,
        source_fps: 1.0 / bvh.frame_time,
        source_frames: bvh.frames(),
    })
}

/// Each mapped joint must hang (directly or through unmapped joints) below its mapped parent.
fn check_topology(bvh: &Bvh, mapping: &[usize; JOINTS]) -> Result<(), BvhError> {
    for j in 1..JOINTS {
        let want = mapping[PARENTS[j] as usize];
        let mut cur = bvh.joints[mapping[j]].parent;
        while let Some(c) = cur {
            if c == want {
                break;
            }
            cur = bvh.joints[c].parent;
        }
        if cur.is_none() {
            return Err(BvhError::new(BvhProblem::Topology {
                joint: bvh.joints[mapping[j]].name.clone(),
                problem: format!(
                    "mapped to {} but not below {:?} (mapped to {})",
                    JOINT_NAMES[j], bvh.joints[want].name, JOINT_NAMES[PARENTS[j] as usize]
                ),
            }));
        }
    }
    Ok(())
}

/// World positions of the rest pose (all channels zero), file units.
fn rest_positions(bvh: &Bvh) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(bvh.joints.len());
    for joint in &bvh.joints {
        let base = joint.parent.map_or(Vec3::ZERO, |p| out[p]);
        out.push(base + joint.offset);
    }
    out
}

/// Metres per unit that makes the rest leg (hip → ankle) closest to the target skeleton's.
fn detect_scale(rest: &[Vec3], mapping: &[usize; JOINTS]) -> f32 {
    let leg = |hip: usize, knee: usize, ankle: usize| {
        (rest[mapping[knee]] - rest[mapping[hip]]).length()
            + (rest[mapping[ankle]] - rest[mapping[knee]]).length()
    };
    let file_leg = 0.5 * (leg(1, 4, 7) + leg(2, 5, 8));
    let target = 0.5
        * (target_bone_length(4)
            + target_bone_length(7)
            + target_bone_length(5)
            + target_bone_length(8));
    UNIT_CANDIDATES
        .into_iter()
        .min_by(|a, b| {
            let ea = (file_leg * a / target).ln().abs();
            let eb = (file_leg * b / target).ln().abs();
            ea.total_cmp(&eb)
        })
        .unwrap_or(1.0)
}

/// Rotation from the T2M rest direction of each joint's bone to the file's rest direction
/// (identity for chain ends and for the girdles, which are fitted from positions).
fn rest_corrections(rest: &[Vec3], mapping: &[usize; JOINTS]) -> [Quat; JOINTS] {
    std::array::from_fn(|j| {
        let kids: Vec<usize> = children(j).collect();
        match kids.as_slice() {
            [c] => {
                let file_dir = (rest[mapping[*c]] - rest[mapping[j]]).normalize_or_zero();
                let ours = Vec3::from_array(RAW_OFFSETS[*c]);
                if file_dir == Vec3::ZERO {
                    Quat::IDENTITY
                } else {
                    Quat::from_rotation_arc(ours, file_dir)
                }
            }
            _ => Quat::IDENTITY,
        }
    })
}

/// Per frame and BVH joint: (translation channels + offset, local rotation).
type LocalFrame = Vec<(Vec3, Quat)>;

fn local_frames(bvh: &Bvh) -> Vec<LocalFrame> {
    (0..bvh.frames())
        .map(|t| {
            let values = bvh.frame(t);
            let mut k = 0;
            bvh.joints
                .iter()
                .map(|joint| {
                    let n = joint.channels.len();
                    let v = &values[k..k + n];
                    k += n;
                    // Position channels are the joint's whole translation (the root's: its
                    // world position) and its OFFSET only the rest pose, as Blender's importer
                    // and exporter and LAFAN1's loader read them: LAFAN1 repeats the first
                    // frame's position in the root OFFSET, and Blender writes position channels
                    // (OFFSET included) on every bone not connected to its parent; added on, the
                    // OFFSET would count twice. A joint without position channels sits at its
                    // OFFSET.
                    let has_position = joint.channels.iter().any(|c| !c.is_rotation());
                    let mut translation = if has_position {
                        Vec3::ZERO
                    } else {
                        joint.offset
                    };
                    for (c, &x) in joint.channels.iter().zip(v) {
                        match c {
                            Channel::Xposition => translation.x += x,
                            Channel::Yposition => translation.y += x,
                            Channel::Zposition => translation.z += x,
                            _ => {}
                        }
                    }
                    (translation, euler_to_quat(&joint.channels, v))
                })
                .collect()
        })
        .collect()
}

/// Frames of `frames` source frames at `frame_time` s each once resampled to `fps` (saturating,
/// so an absurd frame time gives a count the caller refuses instead of a runaway loop).
fn resampled_count(frames: usize, frame_time: f64, fps: f64) -> usize {
    let target_dt = 1.0 / fps;
    if (frame_time - target_dt).abs() < SAME_RATE_TOLERANCE_S || frames < 2 {
        return frames;
    }
    let duration = (frames - 1) as f64 * frame_time;
    (duration / target_dt + 1e-9)
        .floor()
        .min(usize::MAX as f64 / 2.0) as usize
        + 1
}

/// Resamples local frames from `frame_time` seconds per frame to `fps`.
fn resample(frames: &[LocalFrame], frame_time: f64, fps: f64) -> Vec<LocalFrame> {
    let target_dt = 1.0 / fps;
    if (frame_time - target_dt).abs() < SAME_RATE_TOLERANCE_S || frames.len() < 2 {
        return frames.to_vec();
    }
    let count = resampled_count(frames.len(), frame_time, fps);
    (0..count)
        .map(|m| {
            let x = m as f64 * target_dt / frame_time;
            let i = (x.floor() as usize).min(frames.len() - 1);
            let k = (i + 1).min(frames.len() - 1);
            let w = (x - i as f64) as f32;
            frames[i]
                .iter()
                .zip(&frames[k])
                .map(|(a, b)| (a.0.lerp(b.0, w), a.1.slerp(b.1, w)))
                .collect()
        })
        .collect()
}

/// World positions and rotations of every BVH joint for one frame.
fn forward(bvh: &Bvh, frame: &LocalFrame) -> (Vec<Vec3>, Vec<Quat>) {
    let n = bvh.joints.len();
    let mut pos = Vec::with_capacity(n);
    let mut rot: Vec<Quat> = Vec::with_capacity(n);
    for (joint, (t, r)) in bvh.joints.iter().zip(frame) {
        match joint.parent {
            None => {
                pos.push(*t);
                rot.push(*r);
            }
            Some(p) => {
                pos.push(pos[p] + rot[p] * *t);
                rot.push(rot[p] * *r);
            }
        }
    }
    (pos, rot)
}
