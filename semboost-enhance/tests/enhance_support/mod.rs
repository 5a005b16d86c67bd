//! Constructed motions whose enhancement is known by construction: forward kinematics on the
//! T2M rest skeleton (`TARGET_OFFSETS`), 20 fps, with the local rotations kept beside the joints.

#![allow(dead_code)]

use glam::{Quat, Vec3};
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

pub const FPS: f32 = 20.0;
/// A brisk walk (m/s).
pub const WALK_SPEED: f32 = 1.2;
/// Pelvis height of the rest skeleton standing on the floor (m).
pub const PELVIS_HEIGHT: f32 = 0.95;

/// A clip under construction: per-frame root position and local rotations.
#[derive(Clone)]
pub struct Clip {
    pub root: Vec<Vec3>,
    pub local: Vec<[Quat; JOINTS]>,
}

impl Clip {
    /// `frames` frames standing still at the origin, facing north (+Z).
    pub fn standing(frames: usize) -> Self {
        Self {
            root: vec![Vec3::new(0.0, PELVIS_HEIGHT, 0.0); frames],
            local: vec![[Quat::IDENTITY; JOINTS]; frames],
        }
    }

    /// Walking at [`WALK_SPEED`] toward `direction` (horizontal, world frame) while facing it.
    pub fn walking(frames: usize, direction: Vec3) -> Self {
        Self::standing(frames).then_walk(0, direction)
    }

    /// From frame `from` on, walk toward `direction` facing it, continuing from where the root is.
    pub fn then_walk(mut self, from: usize, direction: Vec3) -> Self {
        let d = Vec3::new(direction.x, 0.0, direction.z).normalize();
        let heading = Quat::from_rotation_y(d.x.atan2(d.z));
        let start = self.root[from.saturating_sub(1)];
        let offset = if from == 0 { 0.0 } else { 1.0 };
        for (k, t) in (from..self.len()).enumerate() {
            self.root[t] = start + d * (WALK_SPEED * (k as f32 + offset) / FPS);
            self.local[t][0] = heading;
        }
        self
    }

    pub fn len(&self) -> usize {
        self.root.len()
    }

    /// Sets the local rotation of joint `j` at every frame from `rotation(t)`.
    pub fn with_joint(mut self, j: usize, rotation: impl Fn(usize) -> Quat) -> Self {
        for t in 0..self.len() {
            self.local[t][j] = rotation(t);
        }
        self
    }

    /// Sets joint `j` only for frames `range`.
    pub fn with_joint_in(
        mut self,
        j: usize,
        range: std::ops::Range<usize>,
        rotation: impl Fn(usize) -> Quat,
    ) -> Self {
        for t in range {
            self.local[t][j] = rotation(t);
        }
        self
    }

    pub fn joints(&self) -> Vec<[Vec3; JOINTS]> {
        forward_kinematics(&self.local, &self.root, &TARGET_OFFSETS)
    }
}

/// Head turned `degrees` to the person's left (negative: right), done at the neck so positions see
/// it too.
pub fn neck_yaw(degrees: f32) -> Quat {
    Quat::from_rotation_y(degrees.to_radians())
}

/// Head tilted `degrees` down, at the neck.
pub fn neck_pitch_down(degrees: f32) -> Quat {
    Quat::from_rotation_x(degrees.to_radians())
}

/// Left upper arm swung `degrees` forward (negative: backward) from hanging; 180° points it up.
pub fn left_shoulder_flexion(degrees: f32) -> Quat {
    // The arm hangs along −Y; a turn by −θ about +X takes −Y toward +Z (forward).
    Quat::from_rotation_x(-degrees.to_radians())
}

#[allow(unused_imports)]
pub use joint::{HEAD, LEFT_SHOULDER, NECK};
