//! Control targets (issue #40): bytes as a `--trajectory` / `--control` `.npy` (NaN kept: it
//! means "free"), then the targets' reader, reachability check, errors and `reach_targets` on a
//! rest pose — an error or targets, never a panic, a hang or a runaway allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_motion::control::{reach_targets, ControlTargets};
use semboost_motion::io::npy;
use semboost_motion::kinematics::forward_kinematics_frame;
use semboost_motion::skeleton::{JOINTS, TARGET_OFFSETS};

fuzz_target!(|data: &[u8]| {
    let path = common::scratch_file(data, "npy");
    let Ok(array) = npy::read_array_with_nan(&path) else {
        return;
    };
    let Ok(targets) = ControlTargets::from_array(&array.shape, &array.data) else {
        return;
    };
    let _ = targets.check_reachable();
    // The motion is as long as the targets, bounded by the reader's file-size limit.
    let frames = targets.frames().min(4096);
    let rest = forward_kinematics_frame(
        &[glam::Quat::IDENTITY; JOINTS],
        glam::Vec3::new(0.0, 0.95, 0.0),
        &TARGET_OFFSETS,
    );
    let mut joints = vec![rest; frames];
    reach_targets(&mut joints, &targets);
    let e = targets.errors(&joints);
    assert!(e.count <= targets.count());
    let _ = e.warning();
    assert_eq!(targets.to_array().len(), targets.frames() * JOINTS * 3);
});

mod common;
