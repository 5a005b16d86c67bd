//! A small deterministic walking motion with joint rotations, built by forward kinematics on
//! the target skeleton (so the 263/269 pipeline retargets it without change).
#![allow(dead_code)]

use glam::{EulerRot, Quat, Vec3};
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

/// Parameters of the synthetic walk.
pub struct Walk {
    pub frames: usize,
    /// Initial world heading (radians about +Y; 0 faces +Z).
    pub heading: f32,
    /// Heading change per frame (radians).
    pub turn_rate: f32,
    /// Metres per frame along the heading.
    pub speed: f32,
    /// Torso twist against the pelvis (radians), so hips and shoulders disagree on the facing.
    pub twist: f32,
}

impl Default for Walk {
    fn default() -> Self {
        Self {
            frames: 48,
            heading: 0.7,
            turn_rate: 0.012,
            speed: 0.05,
            twist: 0.15,
        }
    }
}

/// Joints (T, 22) on the floor with the frame-0 root at the XZ origin, and their rotations.
pub fn walk(p: &Walk) -> (Vec<[Vec3; JOINTS]>, Vec<[Quat; JOINTS]>) {
    let mut rots = Vec::with_capacity(p.frames);
    let mut roots = Vec::with_capacity(p.frames);
    let mut pos = Vec3::new(0.0, 0.95, 0.0);
    for t in 0..p.frames {
        let phase = t as f32 * 0.3;
        let heading = p.heading + p.turn_rate * t as f32;
        let mut local = [Quat::IDENTITY; JOINTS];
        local[0] = Quat::from_euler(
            EulerRot::YXZ,
            heading,
            0.05 * phase.sin(),
            0.03 * phase.cos(),
        );
        local[joint::LEFT_HIP] = Quat::from_rotation_x(0.4 * phase.sin());
        local[joint::RIGHT_HIP] = Quat::from_rotation_x(-0.4 * phase.sin());
        local[joint::LEFT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 + phase.cos()));
        local[joint::RIGHT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 - phase.cos()));
        local[joint::SPINE1] = Quat::from_rotation_y(p.twist + 0.05 * phase.sin());
        local[joint::SPINE3] = Quat::from_rotation_x(0.1);
        local[joint::HEAD] = Quat::from_euler(EulerRot::YXZ, 0.3 * (0.5 * phase).sin(), 0.1, 0.0);
        local[joint::LEFT_SHOULDER] = Quat::from_euler(EulerRot::ZXY, 1.1, -0.3 * phase.sin(), 0.1);
        local[joint::RIGHT_SHOULDER] =
            Quat::from_euler(EulerRot::ZXY, -1.1, 0.3 * phase.sin(), -0.1);
        local[joint::LEFT_ELBOW] = Quat::from_rotation_y(0.5);
        local[joint::RIGHT_ELBOW] = Quat::from_rotation_y(-0.5);
        rots.push(local);
        roots.push(pos + Vec3::new(0.0, 0.02 * (2.0 * phase).sin(), 0.0));
        pos += Quat::from_rotation_y(heading) * Vec3::new(0.0, 0.0, p.speed);
    }
    let mut joints = forward_kinematics(&rots, &roots, &TARGET_OFFSETS);
    let floor = joints
        .iter()
        .flatten()
        .map(|v| v.y)
        .fold(f32::INFINITY, f32::min);
    let origin = Vec3::new(joints[0][0].x, floor, joints[0][0].z);
    for f in &mut joints {
        for p in f.iter_mut() {
            *p -= origin;
        }
    }
    (joints, rots)
}
