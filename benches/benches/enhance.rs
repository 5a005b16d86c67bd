//! Semantic Enhancement speed (issue #3 target: one 200-frame clip in under 1 ms): the full
//! description (all six parts, with rotations and positions-only) and the per-frame
//! classifiers the evaluation reuses.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use semboost_enhance::{
    classify_head, classify_left_forearm, classify_trajectory, describe, EnhanceConfig, Part,
};
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

const FRAMES: usize = 200;

/// A 200-frame walk that turns, swings the left arm and looks around.
fn clip() -> (Vec<[Vec3; JOINTS]>, Vec<[Quat; JOINTS]>) {
    let mut root = Vec::with_capacity(FRAMES);
    let mut local = Vec::with_capacity(FRAMES);
    let mut position = Vec3::new(0.0, 0.95, 0.0);
    for t in 0..FRAMES {
        let time = t as f32 / 20.0;
        let heading = 0.4 * time;
        let mut rots = [Quat::IDENTITY; JOINTS];
        rots[0] = Quat::from_rotation_y(heading);
        rots[joint::LEFT_SHOULDER] =
            Quat::from_rotation_x(0.6 * (std::f32::consts::PI * time).sin());
        rots[joint::NECK] = Quat::from_rotation_y(0.9 * (0.5 * time).sin());
        position += Quat::from_rotation_y(heading) * Vec3::Z * (1.2 / 20.0);
        root.push(position);
        local.push(rots);
    }
    (forward_kinematics(&local, &root, &TARGET_OFFSETS), local)
}

fn bench_enhance(c: &mut Criterion) {
    let (joints, rotations) = clip();
    let all = EnhanceConfig {
        parts: Part::ALL.to_vec(),
        ..EnhanceConfig::default()
    };
    let caption = EnhanceConfig::default();
    c.bench_function("enhance/describe_200_frames_all_parts_rotations", |b| {
        b.iter(|| describe(&joints, Some(&rotations), &all).unwrap())
    });
    c.bench_function("enhance/describe_200_frames_caption_parts_positions", |b| {
        b.iter(|| describe(&joints, None, &caption).unwrap())
    });
    c.bench_function("enhance/classify_trajectory_head_forearm_200_frames", |b| {
        b.iter(|| {
            (
                classify_trajectory(&joints).unwrap(),
                classify_head(&joints, None).unwrap(),
                classify_left_forearm(&joints).unwrap(),
            )
        })
    });
}

criterion_group!(benches, bench_enhance);
criterion_main!(benches);
