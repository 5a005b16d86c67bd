//! Turns per-frame targets into joint rotations on the T2M target skeleton: analytic two-bone leg
//! IK (knees bend towards where the foot points), a pelvis that lowers when a planted foot would
//! otherwise be out of reach, spine lean and counter-twist, head gaze and arm poses.
//!
//! Everything is built as *world* rotations and converted to local ones with
//! [`semboost_motion::kinematics::local_rotations_frame`], the docs/design.md convention
//! (`G[j] = G[parent]·L[j]`, the rotation at a joint orients the bones hanging from it).

use glam::{Mat3, Quat, Vec2, Vec3};

use super::body::{ArmPose, BodyCurves};
use super::gait::FootTarget;
use super::trajectory::Trajectory;
use semboost_motion::kinematics::local_rotations_frame;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};
use semboost_motion::smoothing::smooth_f32;

/// Fraction of the full leg length the IK may use: a fully locked knee makes the bend direction
/// undefined and flips it between frames.
const REACH_FRACTION: f32 = 0.995;
/// Pelvis yaw per metre of fore-aft distance between the feet (hips rotate with the stride).
const PELVIS_TWIST_GAIN: f32 = 0.22;
/// Chest counter-rotation relative to the pelvis twist.
const CHEST_COUNTER_TWIST: f32 = -1.6;
/// Tilt of the neck→head bone from "forward" towards "up": the T2M rest offset of the head points
/// forward, real heads sit above the neck and a little ahead.
const NECK_TILT: f32 = 1.3;
/// Share of the head's gaze taken by the neck (the rest by the head joint itself).
const NECK_GAZE_SHARE: f32 = 0.4;
/// Pelvis lowering is spread over this many frames (σ) so the body does not bob abruptly.
const DROP_SMOOTH_SIGMA: f32 = 1.5;
/// Most the pelvis is lowered to keep a foot in reach (m); beyond it the foot gives instead
/// (only in rare, abrupt speed changes), which keeps knees well above the floor.
const MAX_PELVIS_DROP: f32 = 0.14;

fn offset(j: usize) -> Vec3 {
    Vec3::from_array(TARGET_OFFSETS[j])
}

/// Leg joints (hip, knee, ankle, toe) of the left (0) and right (1) leg.
pub const LEGS: [[usize; 4]; 2] = [
    [
        joint::LEFT_HIP,
        joint::LEFT_KNEE,
        joint::LEFT_ANKLE,
        joint::LEFT_FOOT,
    ],
    [
        joint::RIGHT_HIP,
        joint::RIGHT_KNEE,
        joint::RIGHT_ANKLE,
        joint::RIGHT_FOOT,
    ],
];

/// Thigh + shin length of a leg.
pub fn leg_length(leg: usize) -> f32 {
    offset(LEGS[leg][1]).length() + offset(LEGS[leg][2]).length()
}

/// Ankle→toe length of a leg.
pub fn foot_length(leg: usize) -> f32 {
    offset(LEGS[leg][3]).length()
}

/// Rotation whose −Y axis is `down` and whose +Z axis is as close to `forward` as possible.
fn frame_down_forward(down: Vec3, forward: Vec3) -> Quat {
    let y = -down.normalize();
    let mut z = forward - y * forward.dot(y);
    if z.length_squared() < 1e-10 {
        z = y.any_orthonormal_vector();
    }
    let z = z.normalize();
    let x = y.cross(z);
    Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize()
}

/// World rotations of hip and knee that put the ankle at `target` (or as close as the leg
/// reaches), the knee bending towards `knee_dir`.
fn leg_ik(leg: usize, hip: Vec3, target: Vec3, knee_dir: Vec3) -> (Quat, Quat) {
    let l1 = offset(LEGS[leg][1]).length();
    let l2 = offset(LEGS[leg][2]).length();
    let to = target - hip;
    let dist = to
        .length()
        .clamp((l1 - l2).abs() + 1e-3, (l1 + l2) * REACH_FRACTION);
    let u = to.normalize_or(Vec3::NEG_Y);
    let mut bend = knee_dir - u * knee_dir.dot(u);
    if bend.length_squared() < 1e-8 {
        bend = u.any_orthonormal_vector();
    }
    let bend = bend.normalize();
    let cos_a = ((l1 * l1 + dist * dist - l2 * l2) / (2.0 * l1 * dist)).clamp(-1.0, 1.0);
    let sin_a = (1.0 - cos_a * cos_a).sqrt();
    let knee = hip + (u * cos_a + bend * sin_a) * l1;
    let ankle = hip + u * dist;
    (
        frame_down_forward(knee - hip, bend),
        frame_down_forward(ankle - knee, bend),
    )
}

/// Upper-arm rotation in the chest frame for `side` (+1 left, −1 right).
fn arm_rotation(pose: ArmPose, side: f32) -> Quat {
    Quat::from_rotation_z(side * pose.abd)
        * Quat::from_rotation_x(-pose.flex)
        * Quat::from_rotation_y(side * pose.twist)
}

/// Collar rotation in the chest frame: the T2M rest offset of the shoulder hangs below the collar,
/// real shoulders sit out to the side and slightly up.
fn collar_rotation(side: f32) -> Quat {
    Quat::from_rotation_arc(Vec3::NEG_Y, Vec3::new(side, 0.22, -0.05).normalize())
}

/// Everything the rig needs about one frame.
pub struct FrameInput<'a> {
    pub t: usize,
    pub traj: &'a Trajectory,
    pub body: &'a BodyCurves,
    pub feet: [FootTarget; 2],
    pub pelvis_y: f32,
}

/// Pelvis world rotation, position and stride twist (radians) for a frame.
fn pelvis(input: &FrameInput<'_>) -> (Quat, Vec3, f32) {
    let t = input.t;
    let fwd = input.traj.forward(t);
    let root = input.traj.xz[t];
    let ahead =
        |f: &FootTarget| (Vec2::new(f.ankle.x, f.ankle.z) - root).dot(Vec2::new(fwd.x, fwd.z));
    let diff = (ahead(&input.feet[0]) - ahead(&input.feet[1])).clamp(-0.9, 0.9);
    let twist = -PELVIS_TWIST_GAIN * diff;
    let lean = input.body.lean[t];
    let rot =
        Quat::from_rotation_y(input.traj.heading[t] + twist) * Quat::from_rotation_x(0.35 * lean);
    let back = input.body.pelvis_back[t];
    let pos = Vec3::new(root.x, input.pelvis_y, root.y) - fwd * back;
    (rot, pos, twist)
}

/// Pelvis heights lowered where a foot target would be out of reach, smoothed.
pub fn reachable_pelvis_heights(
    traj: &Trajectory,
    body: &BodyCurves,
    feet: &[[FootTarget; 2]],
) -> Vec<f32> {
    let n = feet.len();
    let mut drop = vec![0.0f32; n];
    for t in 0..n {
        let input = FrameInput {
            t,
            traj,
            body,
            feet: feet[t],
            pelvis_y: body.pelvis_height[t],
        };
        let (rot, pos, _) = pelvis(&input);
        for leg in 0..2 {
            let hip = pos + rot * offset(LEGS[leg][0]);
            let reach = leg_length(leg) * REACH_FRACTION * 0.998;
            let a = feet[t][leg].ankle;
            let dxz = Vec2::new(a.x - hip.x, a.z - hip.z)
                .length()
                .min(reach * 0.98);
            let max_y = a.y + (reach * reach - dxz * dxz).sqrt();
            drop[t] = drop[t].max(hip.y - max_y);
        }
    }
    // Widen each dip before smoothing so the smoothed curve still clears every required drop.
    let widened: Vec<f32> = (0..n)
        .map(|t| {
            let lo = t.saturating_sub(3);
            let hi = (t + 4).min(n);
            drop[lo..hi].iter().copied().fold(0.0, f32::max)
        })
        .collect();
    let smoothed = smooth_f32(&widened, DROP_SMOOTH_SIGMA);
    (0..n)
        .map(|t| body.pelvis_height[t] - smoothed[t].max(drop[t]).min(MAX_PELVIS_DROP))
        .collect()
}

/// Local rotations (root in world) and root position of one frame.
pub fn pose_frame(input: &FrameInput<'_>) -> ([Quat; JOINTS], Vec3) {
    let t = input.t;
    let body = input.body;
    let mut g = [Quat::IDENTITY; JOINTS];
    let (root_rot, root_pos, pelvis_twist) = pelvis(input);
    g[joint::PELVIS] = root_rot;
    for (leg, &[hip_j, knee_j, ankle_j, toe_j]) in LEGS.iter().enumerate() {
        let hip = root_pos + root_rot * offset(hip_j);
        let foot = &input.feet[leg];
        let knee_dir = foot.rotation * Vec3::Z;
        let knee_dir = Vec3::new(knee_dir.x, 0.0, knee_dir.z);
        let (gh, gk) = leg_ik(leg, hip, foot.ankle, knee_dir);
        g[hip_j] = gh;
        g[knee_j] = gk;
        g[ankle_j] = foot.rotation;
        g[toe_j] = foot.rotation;
    }
    // Spine: the lean spreads over the three spine joints, the chest counter-twists.
    let lean = body.lean[t];
    g[joint::SPINE1] = root_rot * Quat::from_rotation_x(0.2 * lean);
    g[joint::SPINE2] = g[joint::SPINE1] * Quat::from_rotation_x(0.25 * lean);
    g[joint::SPINE3] = g[joint::SPINE2]
        * Quat::from_rotation_x(0.2 * lean)
        * Quat::from_rotation_y(CHEST_COUNTER_TWIST * pelvis_twist);
    let chest = g[joint::SPINE3];
    // Head: the face looks by yaw/pitch relative to the chest, the head stays roughly level.
    let (hy, hp) = (body.head_yaw[t], body.head_pitch[t]);
    let level = Quat::from_rotation_x(-0.8 * lean);
    g[joint::NECK] = chest
        * level
        * Quat::from_rotation_y(NECK_GAZE_SHARE * hy)
        * Quat::from_rotation_x(-NECK_GAZE_SHARE * hp)
        * Quat::from_rotation_x(-NECK_TILT);
    g[joint::HEAD] = chest * level * Quat::from_rotation_y(hy) * Quat::from_rotation_x(-hp);
    // Arms, with the gait's swing opposite to the same-side leg.
    let fwd = input.traj.forward(t);
    let ahead = |f: &FootTarget| (f.ankle - root_pos).dot(fwd);
    let diff = (ahead(&input.feet[0]) - ahead(&input.feet[1])).clamp(-0.9, 0.9);
    let arms = [
        (
            joint::LEFT_COLLAR,
            joint::LEFT_SHOULDER,
            joint::LEFT_ELBOW,
            joint::LEFT_WRIST,
            1.0,
        ),
        (
            joint::RIGHT_COLLAR,
            joint::RIGHT_SHOULDER,
            joint::RIGHT_ELBOW,
            joint::RIGHT_WRIST,
            -1.0,
        ),
    ];
    for (i, (collar, shoulder, elbow, wrist, side)) in arms.into_iter().enumerate() {
        let mut pose = body.arms[i][t];
        pose.flex -= side * body.swing_gain[t] * diff;
        g[collar] = chest * collar_rotation(side);
        g[shoulder] = chest * arm_rotation(pose, side);
        g[elbow] = g[shoulder] * Quat::from_rotation_x(-pose.elbow);
        g[wrist] = g[elbow];
    }
    for q in &mut g {
        *q = q.normalize();
    }
    (local_rotations_frame(&g), root_pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_ik_reaches_reachable_targets() {
        let hip = Vec3::new(0.1, 0.85, 0.0);
        for target in [
            Vec3::new(0.1, 0.1, 0.2),
            Vec3::new(0.15, 0.3, -0.25),
            Vec3::new(0.0, 0.5, 0.4),
        ] {
            let (gh, gk) = leg_ik(0, hip, target, Vec3::Z);
            let knee = hip + gh * offset(joint::LEFT_KNEE);
            let ankle = knee + gk * offset(joint::LEFT_ANKLE);
            assert!((ankle - target).length() < 1e-4, "{ankle} vs {target}");
            // Knee bends forward: it lies ahead of the hip→ankle line.
            let mid = (hip + ankle) / 2.0;
            assert!((knee - mid).z > -1e-4);
        }
    }

    #[test]
    fn arm_rotation_raises_arms_the_expected_way() {
        use std::f32::consts::FRAC_PI_2;
        let down = Vec3::NEG_Y;
        let overhead = arm_rotation(ArmPose::new(3.0, 0.0, 0.0, 0.0), 1.0) * down;
        assert!(overhead.y > 0.95);
        let left_side = arm_rotation(ArmPose::new(0.0, FRAC_PI_2, 0.0, 0.0), 1.0) * down;
        assert!(left_side.x > 0.99);
        let right_side = arm_rotation(ArmPose::new(0.0, FRAC_PI_2, 0.0, 0.0), -1.0) * down;
        assert!(right_side.x < -0.99);
        // Wave pose: forearm points up.
        let wave = ArmPose::new(0.0, FRAC_PI_2, FRAC_PI_2, FRAC_PI_2);
        for side in [1.0, -1.0] {
            let forearm = arm_rotation(wave, side) * Quat::from_rotation_x(-wave.elbow) * down;
            assert!(forearm.y > 0.99, "{forearm}");
        }
    }
}
