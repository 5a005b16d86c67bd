//! Feature pipeline speed (issue #2 target: ≥ 50× the reference numpy `process_file` per clip;
//! the numpy timing is `benches/reference/process_file_numpy.py`).
//!
//! Run: `cargo bench -p semboost-benches --bench features`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::{EulerRot, Quat, Vec3};
use semboost_motion::features::{features_263, features_269, recover_from_269, recover_from_ric};
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

/// A walking, turning clip with joint rotations (FK on the target skeleton).
fn synthetic_clip(frames: usize) -> (Vec<[Vec3; JOINTS]>, Vec<[Quat; JOINTS]>) {
    let mut rots = Vec::with_capacity(frames);
    let mut roots = Vec::with_capacity(frames);
    let mut pos = Vec3::new(0.0, 0.95, 0.0);
    for t in 0..frames {
        let phase = t as f32 * 0.3;
        let heading = 0.5 + 0.01 * t as f32;
        let mut local = [Quat::IDENTITY; JOINTS];
        local[0] = Quat::from_euler(EulerRot::YXZ, heading, 0.05 * phase.sin(), 0.0);
        local[joint::LEFT_HIP] = Quat::from_rotation_x(0.4 * phase.sin());
        local[joint::RIGHT_HIP] = Quat::from_rotation_x(-0.4 * phase.sin());
        local[joint::LEFT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 + phase.cos()));
        local[joint::RIGHT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 - phase.cos()));
        local[joint::SPINE1] = Quat::from_rotation_y(0.1 * phase.sin());
        local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(1.1);
        local[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(-1.1);
        rots.push(local);
        roots.push(pos);
        pos += Quat::from_rotation_y(heading) * Vec3::new(0.0, 0.0, 0.05);
    }
    (forward_kinematics(&rots, &roots, &TARGET_OFFSETS), rots)
}

fn bench_features(c: &mut Criterion) {
    let mut group = c.benchmark_group("features");
    for frames in [200usize] {
        let (joints, rots) = synthetic_clip(frames);
        group.bench_with_input(
            BenchmarkId::new("joints_to_263", frames),
            &joints,
            |b, j| b.iter(|| features_263(std::hint::black_box(j)).unwrap()),
        );
        group.bench_with_input(
            BenchmarkId::new("joints_to_269", frames),
            &(&joints, &rots),
            |b, (j, r)| b.iter(|| features_269(std::hint::black_box(j), r).unwrap()),
        );
        let f263 = features_263(&joints).unwrap();
        group.bench_with_input(BenchmarkId::new("263_to_joints", frames), &f263, |b, f| {
            b.iter(|| recover_from_ric(std::hint::black_box(f)).unwrap())
        });
        let f269 = features_269(&joints, &rots).unwrap();
        group.bench_with_input(BenchmarkId::new("269_to_joints", frames), &f269, |b, f| {
            b.iter(|| recover_from_269(std::hint::black_box(f)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench_features);
criterion_main!(benches);
