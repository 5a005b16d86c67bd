//! What a generated motion does, measured from its joints as `models/check_motion.py` does:
//! forward travel along the initial facing, net yaw (HumanML3D's across rule), joint speeds.
#![allow(dead_code)]

use glam::Vec3;
use semboost_motion::skeleton::{joint, JOINTS};

/// Frames averaged for a start / end heading (`EDGE` of check_motion.py).
const EDGE: usize = 5;

/// Body heading per frame (radians, unwrapped): forward = up × across, across = right − left of
/// hips plus shoulders.
pub fn heading(joints: &[[Vec3; JOINTS]]) -> Vec<f32> {
    let mut out: Vec<f32> = Vec::with_capacity(joints.len());
    for p in joints {
        let across = (p[joint::RIGHT_HIP] - p[joint::LEFT_HIP])
            + (p[joint::RIGHT_SHOULDER] - p[joint::LEFT_SHOULDER]);
        let fwd = Vec3::Y.cross(across);
        let mut yaw = fwd.x.atan2(fwd.z);
        if let Some(prev) = out.last() {
            while yaw - prev > std::f32::consts::PI {
                yaw -= std::f32::consts::TAU;
            }
            while yaw - prev < -std::f32::consts::PI {
                yaw += std::f32::consts::TAU;
            }
        }
        out.push(yaw);
    }
    out
}

/// (forward travel in metres along the initial facing, net yaw in degrees) over `joints`.
pub fn travel_and_yaw(joints: &[[Vec3; JOINTS]]) -> (f32, f32) {
    let yaw = heading(joints);
    let edge = EDGE.min(yaw.len());
    let mean = |s: &[f32]| s.iter().sum::<f32>() / s.len() as f32;
    let psi0 = mean(&yaw[..edge]);
    let psi1 = mean(&yaw[yaw.len() - edge..]);
    let (first, last) = (
        joints[0][joint::PELVIS],
        joints[joints.len() - 1][joint::PELVIS],
    );
    let disp = last - first;
    let travel = disp.x * psi0.sin() + disp.z * psi0.cos();
    (travel, (psi1 - psi0).to_degrees())
}

/// Largest joint speed (m per frame) between frames t and t + 1.
pub fn max_joint_step(joints: &[[Vec3; JOINTS]], t: usize) -> f32 {
    (0..JOINTS)
        .map(|j| (joints[t + 1][j] - joints[t][j]).length())
        .fold(0.0, f32::max)
}

/// The `q`-quantile (0..1) of `values`.
pub fn quantile(mut values: Vec<f32>, q: f32) -> f32 {
    values.sort_by(f32::total_cmp);
    let i = ((values.len() - 1) as f32 * q).round() as usize;
    values[i]
}
