//! Spatial control on the shipped demo model (issue #40): dense paths, sparse waypoints and a
//! hand keyframe are met in the targets' world; impossible targets are refused before sampling.
//! The paths here are this test's own (the held-out suite of `semboost eval control` is
//! configs/eval/control_suite.toml).

mod common;

use std::ops::ControlFlow;

use common::demo::{ddim, model};
use semboost_motion::control::ControlTargets;
use semboost_motion::skeleton::{joint, JOINTS};

const FRAMES: usize = 100;

fn sampler(seed: u64) -> semboost_diffusion::SamplerConfig {
    ddim(20, seed)
}

/// A quarter circle of radius 2 m starting at (1, −1) heading +X, walked at 1.1 m/s.
fn arc() -> Vec<Option<[f32; 2]>> {
    (0..FRAMES)
        .map(|t| {
            let a = (t as f32 / (FRAMES - 1) as f32) * std::f32::consts::FRAC_PI_2;
            Some([1.0 + 2.0 * a.sin(), -1.0 + 2.0 * (1.0 - a.cos())])
        })
        .collect()
}

fn generate(
    text: &str,
    targets: &ControlTargets,
) -> semboost_diffusion::pipeline::ControlledMotion {
    model()
        .generate_controlled(text, targets, &sampler(0), &mut |_| {
            ControlFlow::Continue(())
        })
        .expect("controlled generation")
}

#[test]
fn a_dense_path_is_followed_in_the_world() {
    let targets = ControlTargets::trajectory(&arc());
    let out = generate("a person walks", &targets);
    let joints = &out.motion.joints;
    assert_eq!(joints.len(), FRAMES);
    eprintln!(
        "dense arc: mean {:.4} m, max {:.4} m",
        out.errors.mean_m, out.errors.max_m
    );
    assert!(
        out.errors.mean_m <= 0.01,
        "mean pelvis error {} m",
        out.errors.mean_m
    );
    assert!(
        out.errors.max_m <= 0.05,
        "max pelvis error {} m",
        out.errors.max_m
    );
    // The body faces along the path at the start (+X), not the canonical +Z.
    let across = joints[5][joint::RIGHT_HIP] - joints[5][joint::LEFT_HIP];
    let forward = glam::Vec3::Y.cross(across).normalize();
    assert!(forward.x > 0.7, "faces {forward:?} at frame 5");
}

#[test]
fn sparse_waypoints_are_met_at_their_frames() {
    let mut points = vec![None; FRAMES];
    points[0] = Some([0.0, 0.0]);
    points[40] = Some([-1.5, 1.0]);
    points[99] = Some([-1.0, 3.5]);
    let targets = ControlTargets::trajectory(&points);
    let out = generate("a person walks forward", &targets);
    eprintln!("waypoints: max {:.4} m", out.errors.max_m);
    assert_eq!(out.errors.count, 3);
    assert!(
        out.errors.max_m <= 0.05,
        "waypoint error {} m",
        out.errors.max_m
    );
}

#[test]
fn a_hand_keyframe_is_met() {
    let mut data = vec![f32::NAN; FRAMES * JOINTS * 3];
    let at = |t: usize, j: usize| (t * JOINTS + j) * 3;
    data[at(0, joint::PELVIS)..][..3].copy_from_slice(&[0.0, 0.95, 0.0]);
    data[at(60, joint::RIGHT_WRIST)..][..3].copy_from_slice(&[-0.35, 1.6, 0.35]);
    let targets = ControlTargets::from_array(&[FRAMES, JOINTS, 3], &data).unwrap();
    let out = generate("a person raises his right hand", &targets);
    let wrist = out.motion.joints[60][joint::RIGHT_WRIST];
    eprintln!(
        "hand keyframe: wrist at {wrist:?}, max error {:.4} m",
        out.errors.max_m
    );
    assert!(
        out.errors.max_m <= 0.05,
        "keyframe error {} m",
        out.errors.max_m
    );
}

#[test]
fn unreachable_targets_are_refused_before_sampling() {
    let mut points = vec![None; FRAMES];
    points[0] = Some([0.0, 0.0]);
    points[10] = Some([0.0, 20.0]);
    let targets = ControlTargets::trajectory(&points);
    let mut called = false;
    let err = model()
        .generate_controlled("a person runs", &targets, &sampler(0), &mut |_| {
            called = true;
            ControlFlow::Continue(())
        })
        .unwrap_err()
        .to_string();
    assert!(!called, "sampling started");
    assert!(
        err.contains("frames 0 and 10") && err.contains("m/s"),
        "{err}"
    );
    let long = ControlTargets::trajectory(&vec![Some([0.0, 0.0]); 500]);
    let err = model()
        .generate_controlled("a person walks", &long, &sampler(0), &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap_err()
        .to_string();
    assert!(err.contains("500 frames"), "{err}");
}
