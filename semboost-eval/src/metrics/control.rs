//! Spatial-control metrics (issue #40) as OmniControl reports them (its
//! `data_loaders/humanml/utils/metrics.py`): the control error over the controlled joints and
//! frames, the share of trajectories with any target missed by more than 50 cm
//! (`calculate_trajectory_error`, strict), and the foot skating ratio
//! (`calculate_skating_ratio`, ported line by line and checked against it in
//! `tests/control_metrics_golden.rs`).

use glam::Vec3;
use semboost_motion::control::ControlTargets;
use semboost_motion::skeleton::JOINTS;

/// A foot below this height (m) in two adjacent frames is on the ground.
pub const SKATING_HEIGHT_M: f32 = 0.05;
/// A grounded foot faster than this (m/s), in its frame and on the window's average, skates.
pub const SKATING_SPEED_MPS: f32 = 0.5;
/// Frames of the centred moving average of foot speed (`uniform_filter1d(size=5, mode='constant')`).
pub const SKATING_WINDOW: usize = 5;
/// A trajectory fails when any of its targets is missed by more than this (m).
pub const TRAJECTORY_FAIL_M: f64 = 0.5;
/// The feet OmniControl measures: left and right toe (HumanML3D joints 10, 11).
const FEET: [usize; 2] = [10, 11];

/// `calculate_skating_ratio` of one motion at `fps`: the share of frame pairs in which either
/// toe is grounded in both frames and slides faster than [`SKATING_SPEED_MPS`], in the pair and
/// on the [`SKATING_WINDOW`]-frame average. 0 for fewer than 2 frames.
///
/// # Shapes
/// `joints`: (T, 22), metres, y up.
pub fn skating_ratio(joints: &[[Vec3; JOINTS]], fps: f32) -> f64 {
    let pairs = joints.len().saturating_sub(1);
    if pairs == 0 {
        return 0.0;
    }
    let mut skating = vec![false; pairs];
    for foot in FEET {
        let speed: Vec<f32> = joints
            .windows(2)
            .map(|w| {
                let d = w[1][foot] - w[0][foot];
                (d.x * d.x + d.z * d.z).sqrt() * fps
            })
            .collect();
        let average = moving_average_zero_padded(&speed, SKATING_WINDOW);
        for t in 0..pairs {
            let grounded =
                joints[t][foot].y < SKATING_HEIGHT_M && joints[t + 1][foot].y < SKATING_HEIGHT_M;
            if grounded && speed[t] > SKATING_SPEED_MPS && average[t] > SKATING_SPEED_MPS {
                skating[t] = true;
            }
        }
    }
    skating.iter().filter(|&&s| s).count() as f64 / pairs as f64
}

/// scipy's `uniform_filter1d(x, size, mode='constant', cval=0, origin=0)`: the mean of the
/// `size` values centred on each (for an even size, one more before), zeros outside.
fn moving_average_zero_padded(x: &[f32], size: usize) -> Vec<f32> {
    let before = size / 2;
    (0..x.len())
        .map(|i| {
            let sum: f64 = (0..size)
                .filter_map(|k| (i + k).checked_sub(before))
                .filter_map(|j| x.get(j))
                .map(|&v| v as f64)
                .sum();
            (sum / size as f64) as f32
        })
        .collect()
}

/// Control metrics over a set of controlled motions.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ControlMetrics {
    /// Motions measured.
    pub motions: usize,
    /// Mean distance (m) between targets and joints, over every target of every motion.
    pub mean_error_m: f64,
    /// Largest such distance (m).
    pub max_error_m: f64,
    /// Share of motions with any target missed by more than [`TRAJECTORY_FAIL_M`].
    pub fail_share: f64,
    /// Mean [`skating_ratio`].
    pub skating_ratio: f64,
}

/// [`ControlMetrics`] of `(joints, targets)` pairs at `fps`.
pub fn control_metrics(runs: &[(&[[Vec3; JOINTS]], &ControlTargets)], fps: f32) -> ControlMetrics {
    let mut m = ControlMetrics {
        motions: runs.len(),
        ..ControlMetrics::default()
    };
    let (mut total, mut count) = (0.0, 0usize);
    for (joints, targets) in runs {
        let e = targets.errors(joints);
        total += e.mean_m * e.count as f64;
        count += e.count;
        m.max_error_m = m.max_error_m.max(e.max_m);
        m.fail_share += f64::from(u8::from(e.max_m > TRAJECTORY_FAIL_M));
        m.skating_ratio += skating_ratio(joints, fps);
    }
    if !runs.is_empty() {
        m.fail_share /= runs.len() as f64;
        m.skating_ratio /= runs.len() as f64;
    }
    if count > 0 {
        m.mean_error_m = total / count as f64;
    }
    m
}

/// [`skating_ratio`] averaged over uncontrolled motions (the baseline of the same prompts).
pub fn mean_skating_ratio(motions: &[&[[Vec3; JOINTS]]], fps: f32) -> f64 {
    if motions.is_empty() {
        return 0.0;
    }
    motions.iter().map(|m| skating_ratio(m, fps)).sum::<f64>() / motions.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_moving_average_pads_with_zeros() {
        let avg = moving_average_zero_padded(&[5.0, 5.0, 5.0, 5.0, 5.0, 5.0], 5);
        assert_eq!(avg, vec![3.0, 4.0, 5.0, 5.0, 4.0, 3.0]);
    }

    #[test]
    fn a_sliding_grounded_foot_skates_and_a_lifted_one_does_not() {
        let slide: Vec<[Vec3; JOINTS]> = (0..20)
            .map(|t| [Vec3::new(0.03 * t as f32, 0.0, 0.0); JOINTS])
            .collect();
        // 3 cm a frame at 20 fps is 0.6 m/s; the zero-padded average is 0.36 and 0.48 m/s in
        // the first and last two pairs, under the threshold.
        assert!((skating_ratio(&slide, 20.0) - 15.0 / 19.0).abs() < 1e-9);
        let lifted: Vec<[Vec3; JOINTS]> =
            slide.iter().map(|f| f.map(|p| p + Vec3::Y * 0.2)).collect();
        assert_eq!(skating_ratio(&lifted, 20.0), 0.0);
    }
}
