//! Foot-contact cleanup of generated joints (issue #22): what an animator does before using a
//! diffusion model's output, in four steps on the recovered `(T, 22, 3)` joints.
//!
//! 1. **Temporal smoothing** (Gaussian, σ = 2 frames = 0.1 s): a diffusion sample carries
//!    frame-to-frame jitter of a few centimetres that reads as trembling feet and hands; 0.1 s
//!    keeps a jump's flight (≥ 0.3 s) and a wave's swing (≈ 0.25 s a half-cycle) intact.
//! 2. **Bone lengths**: each bone is set back to the skeleton's length along its own direction
//!    (root outward), since `recover_from_ric` positions do not enforce them.
//! 3. **Planted feet**: a foot joint near its lowest height (within 5 cm of its 5th percentile,
//!    the motion's own floor) that moves less than 4.5 cm in a frame is taken to be in contact,
//!    like HumanML3D's foot-contact rule (height and velocity thresholds); the whole body is then
//!    shifted horizontally by the opposite of the planted feet's mean slide, so a planted foot
//!    stays where it was put and the body's travel comes from pushing off it.
//! 4. **Floor**: a frame whose lowest foot joint is below y = 0 is lifted onto the floor.
//!
//! `semboost generate` applies it to every joint output (not to `--features`); `--raw-joints`
//! turns it off. models/TRAINING.md reports the shipped model's numbers both ways.

use glam::{DVec3, Vec3};

use crate::skeleton::{target_bone_length, JOINTS, PARENTS};
use crate::smoothing::gaussian_filter1d_nearest;

/// Foot joints: left ankle, left toe, right ankle, right toe (HumanML3D indices).
pub const FOOT_JOINTS: [usize; 4] = [7, 10, 8, 11];

/// Settings of [`clean_up`].
#[derive(Clone, Debug, PartialEq)]
pub struct CleanupConfig {
    /// Gaussian σ of the temporal smoothing, frames (0 = none).
    pub smooth_sigma_frames: f32,
    /// Reset bone lengths to the skeleton's.
    pub fix_bones: bool,
    /// A foot joint this close (m) to its lowest height may be in contact.
    pub contact_height_m: f32,
    /// …and moves less than this (m) from one frame to the next.
    pub contact_step_m: f32,
    /// Lift frames whose feet are below the floor.
    pub fix_floor: bool,
}

impl Default for CleanupConfig {
    fn default() -> Self {
        Self {
            smooth_sigma_frames: 2.0,
            fix_bones: true,
            contact_height_m: 0.05,
            contact_step_m: 0.045,
            fix_floor: true,
        }
    }
}

/// What [`clean_up`] changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleanupReport {
    /// Frame pairs with at least one foot joint in contact.
    pub contact_frames: usize,
    /// Total horizontal shift applied to the last frame (m).
    pub final_shift_m: f32,
    /// Largest lift onto the floor (m).
    pub max_lift_m: f32,
}

/// Cleans `joints` in place (see the module docs); a motion shorter than 2 frames is left as is.
pub fn clean_up(joints: &mut [[Vec3; JOINTS]], config: &CleanupConfig) -> CleanupReport {
    if joints.len() < 2 {
        return CleanupReport::default();
    }
    if config.smooth_sigma_frames > 0.0 {
        smooth(joints, config.smooth_sigma_frames);
    }
    if config.fix_bones {
        for frame in joints.iter_mut() {
            fix_bone_lengths(frame);
        }
    }
    let contacts = foot_contacts(joints, config);
    let mut report = CleanupReport {
        contact_frames: contacts.iter().filter(|c| c.iter().any(|&x| x)).count(),
        final_shift_m: pin_planted_feet(joints, &contacts),
        max_lift_m: 0.0,
    };
    if config.fix_floor {
        report.max_lift_m = lift_onto_floor(joints);
    }
    report
}

/// Gaussian smoothing of every joint's path.
fn smooth(joints: &mut [[Vec3; JOINTS]], sigma: f32) {
    for j in 0..JOINTS {
        let path: Vec<DVec3> = joints.iter().map(|f| f[j].as_dvec3()).collect();
        for (frame, p) in joints
            .iter_mut()
            .zip(gaussian_filter1d_nearest(&path, sigma as f64))
        {
            frame[j] = p.as_vec3();
        }
    }
}

/// Each bone back to the skeleton's length along its current direction, root outward (a parent
/// always precedes its child in HumanML3D's joint order).
fn fix_bone_lengths(frame: &mut [Vec3; JOINTS]) {
    let original = *frame;
    for j in 1..JOINTS {
        let parent = PARENTS[j] as usize;
        let dir = (original[j] - original[parent]).normalize_or_zero();
        frame[j] = frame[parent] + dir * target_bone_length(j);
    }
}

/// `contacts[t][k]`: foot joint `FOOT_JOINTS[k]` planted from frame `t` to `t + 1`.
fn foot_contacts(joints: &[[Vec3; JOINTS]], config: &CleanupConfig) -> Vec<[bool; 4]> {
    let floors = FOOT_JOINTS.map(|j| lowest_height(joints, j));
    joints
        .windows(2)
        .map(|pair| {
            std::array::from_fn(|k| {
                let j = FOOT_JOINTS[k];
                let low = |f: &[Vec3; JOINTS]| f[j].y - floors[k] < config.contact_height_m;
                let step = horizontal(pair[1][j] - pair[0][j]).length();
                low(&pair[0]) && low(&pair[1]) && step < config.contact_step_m
            })
        })
        .collect()
}

/// The 5th percentile of joint `j`'s height (its resting height on the motion's floor).
fn lowest_height(joints: &[[Vec3; JOINTS]], j: usize) -> f32 {
    let mut ys: Vec<f32> = joints.iter().map(|f| f[j].y).collect();
    ys.sort_by(f32::total_cmp);
    ys[(ys.len() - 1) * 5 / 100]
}

fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// Shifts every frame by the opposite of the planted feet's accumulated slide; returns the length
/// of the last frame's shift.
fn pin_planted_feet(joints: &mut [[Vec3; JOINTS]], contacts: &[[bool; 4]]) -> f32 {
    let original = joints.to_vec();
    let mut shift = Vec3::ZERO;
    for (t, planted) in contacts.iter().enumerate() {
        let slides: Vec<Vec3> = (0..4)
            .filter(|&k| planted[k])
            .map(|k| horizontal(original[t + 1][FOOT_JOINTS[k]] - original[t][FOOT_JOINTS[k]]))
            .collect();
        if !slides.is_empty() {
            shift -= slides.iter().copied().sum::<Vec3>() / slides.len() as f32;
        }
        for p in joints[t + 1].iter_mut() {
            *p += shift;
        }
    }
    shift.length()
}

/// Lifts each frame whose lowest foot joint is below y = 0 onto the floor; returns the largest
/// lift.
fn lift_onto_floor(joints: &mut [[Vec3; JOINTS]]) -> f32 {
    let mut max_lift = 0.0f32;
    for frame in joints.iter_mut() {
        let lowest = FOOT_JOINTS
            .iter()
            .map(|&j| frame[j].y)
            .fold(f32::INFINITY, f32::min);
        if lowest < 0.0 {
            for p in frame.iter_mut() {
                p.y -= lowest;
            }
            max_lift = max_lift.max(-lowest);
        }
    }
    max_lift
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics_frame;
    use crate::skeleton::TARGET_OFFSETS;
    use glam::Quat;

    /// A standing T-pose whose root drifts `drift` m per frame along +X and sinks 2 cm below the
    /// floor, with both feet on the floor the whole time.
    fn sliding_stand(frames: usize, drift: f32) -> Vec<[Vec3; JOINTS]> {
        let rest = forward_kinematics_frame(&[Quat::IDENTITY; JOINTS], Vec3::ZERO, &TARGET_OFFSETS);
        let floor = FOOT_JOINTS
            .iter()
            .map(|&j| rest[j].y)
            .fold(f32::INFINITY, f32::min);
        (0..frames)
            .map(|t| rest.map(|p| p + Vec3::new(drift * t as f32, -floor - 0.02, 0.0)))
            .collect()
    }

    #[test]
    fn planted_feet_stop_sliding_and_rise_onto_the_floor() {
        let mut joints = sliding_stand(40, 0.01);
        let report = clean_up(&mut joints, &CleanupConfig::default());
        for t in 1..joints.len() {
            for &j in &FOOT_JOINTS {
                let slide = horizontal(joints[t][j] - joints[t - 1][j]).length();
                assert!(slide < 1e-4, "frame {t}, joint {j}: {slide}");
            }
        }
        assert_eq!(report.contact_frames, 39);
        assert!((report.final_shift_m - 0.39).abs() < 0.02, "{report:?}");
        assert!((report.max_lift_m - 0.02).abs() < 1e-3, "{report:?}");
        let lowest = joints
            .iter()
            .flat_map(|f| FOOT_JOINTS.map(|j| f[j].y))
            .fold(f32::INFINITY, f32::min);
        assert!(lowest.abs() < 1e-5, "{lowest}");
    }

    #[test]
    fn fast_moving_feet_are_not_contacts_and_bones_get_their_lengths_back() {
        // 10 cm a frame is a step, not a slide: nothing is pinned.
        let mut joints = sliding_stand(30, 0.1);
        for frame in joints.iter_mut() {
            frame[21] += Vec3::new(0.0, 0.1, 0.0); // stretched right forearm
        }
        let config = CleanupConfig {
            smooth_sigma_frames: 0.0,
            ..CleanupConfig::default()
        };
        let before = joints[29][0];
        let report = clean_up(&mut joints, &config);
        assert_eq!(report.contact_frames, 0);
        assert!((joints[29][0].x - before.x).abs() < 1e-5);
        let forearm = (joints[5][21] - joints[5][PARENTS[21] as usize]).length();
        assert!((forearm - target_bone_length(21)).abs() < 1e-5);
    }

    #[test]
    fn one_frame_is_left_alone() {
        let mut joints = sliding_stand(1, 0.0);
        let copy = joints.clone();
        assert_eq!(
            clean_up(&mut joints, &CleanupConfig::default()),
            CleanupReport::default()
        );
        assert_eq!(joints, copy);
    }
}
