//! Biovision Hierarchy (BVH) motion files: a parser with line-numbered errors, a writer, export
//! of 22-joint HumanML3D motions and import of BVH skeletons with the same topology under common
//! joint names (issue #4).
//!
//! Format reference: the Biovision BVH description (Meredith & Maddock, "Motion Capture File
//! Formats Explained", 2001): a `HIERARCHY` of joints with `OFFSET`s and `CHANNELS`, then a
//! `MOTION` block of one line of channel values per frame. A joint's local transform is the
//! translation `OFFSET` (+ position channels) followed by its rotation channels composed in the
//! listed order (`Zrotation Xrotation Yrotation` = `Rz·Rx·Ry`), angles in degrees. This is the
//! joint-rotation convention of docs/design.md (`G[j] = G[parent]·L[j]`,
//! `p[j] = p[parent] + G[parent]·offset[j]`), so our rotations are written as they are.
//!
//! Files written here use **centimetres** and **20 fps**, root channels
//! `Xposition Yposition Zposition Zrotation Xrotation Yrotation` and `Zrotation Xrotation
//! Yrotation` elsewhere (the CMU/Blender-friendly ZXY order), root `OFFSET 0 0 0`.

mod error;
mod euler;
pub mod export;
mod fit;
mod from_features;
pub mod import;
mod kabsch;
pub mod names;
mod parse;
mod write;

pub use error::{BvhError, BvhProblem};
pub use euler::{euler_to_quat, quat_to_euler_zxy};
pub use export::{
    bvh_from_joints, bvh_from_joints_with, bvh_from_rotations, fit_joints, rotations_from_joints,
    ExportUnits, FittedJoints, Girdles, GIRDLE_CHILDREN,
};
pub use from_features::bvh_from_features;
pub use import::{import_bvh, ImportOptions, ImportedMotion};
pub use names::{NameMap, STANDARD_NAMES};
pub use parse::{parse_bvh, read_bvh};
pub use write::{write_bvh, write_bvh_file};

use glam::Vec3;

/// One channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// Parses a channel name (case-insensitive, as many exporters vary the case).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }

    /// Unit axis of the channel.
    pub fn axis(self) -> Vec3 {
        match self {
            Channel::Xposition | Channel::Xrotation => Vec3::X,
            Channel::Yposition | Channel::Yrotation => Vec3::Y,
            Channel::Zposition | Channel::Zrotation => Vec3::Z,
        }
    }
}

/// One joint of a BVH hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    /// Index of the parent joint (`None` for the root).
    pub parent: Option<usize>,
    /// Offset from the parent in the parent's frame (file units).
    pub offset: Vec3,
    pub channels: Vec<Channel>,
    /// `End Site` offset, if the joint ends a chain.
    pub end_site: Option<Vec3>,
}

/// A parsed or constructed BVH file. Joints are in file order (parents before children).
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Channel values, `frames × channel_count()`, in joint then channel order.
    pub motion: Vec<f32>,
}

impl Bvh {
    /// Total channels per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        match self.channel_count() {
            0 => 0,
            n => self.motion.len() / n,
        }
    }

    /// Channel values of frame `t`.
    pub fn frame(&self, t: usize) -> &[f32] {
        let n = self.channel_count();
        &self.motion[t * n..(t + 1) * n]
    }

    /// Index of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}
