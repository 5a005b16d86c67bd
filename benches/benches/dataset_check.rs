//! `semboost dataset check` speed over a generated 10,000-clip HumanML3D-layout directory.
//!
//! The setup writes small synthetic clips (a few distinct walks copied under 10,000 ids, with
//! joints, 263 features, captions, Mean/Std and split files) into a temporary directory once;
//! each iteration validates the whole directory. Run:
//! `cargo bench -p semboost-benches --bench dataset_check`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use semboost_motion::dataset::{
    check_dataset, format_caption_line, Caption, DatasetLayout, FeatureSet, FeatureStats, Split,
};
use semboost_motion::features::{features_263, recover_from_ric};
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy;
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

/// Clips in the generated directory (issue #2's benchmark size).
const CLIPS: usize = 10_000;
/// Joint frames per synthetic clip (small, to keep the directory ~0.5 GB).
const FRAMES: usize = 40;
/// Distinct motions copied under the clip ids.
const DISTINCT: usize = 8;

fn walk(frames: usize, variant: usize) -> Vec<[Vec3; JOINTS]> {
    let mut rots = Vec::with_capacity(frames);
    let mut roots = Vec::with_capacity(frames);
    let mut pos = Vec3::new(0.0, 0.95, 0.0);
    for t in 0..frames {
        let phase = t as f32 * (0.2 + 0.02 * variant as f32);
        let heading = variant as f32 + 0.01 * t as f32;
        let mut local = [Quat::IDENTITY; JOINTS];
        local[0] = Quat::from_rotation_y(heading);
        local[joint::LEFT_HIP] = Quat::from_rotation_x(0.4 * phase.sin());
        local[joint::RIGHT_HIP] = Quat::from_rotation_x(-0.4 * phase.sin());
        local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(1.1);
        local[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(-1.1);
        rots.push(local);
        roots.push(pos);
        pos += Quat::from_rotation_y(heading) * Vec3::new(0.0, 0.0, 0.05);
    }
    forward_kinematics(&rots, &roots, &TARGET_OFFSETS)
}

/// The bytes of a .npy written by the project's own writer.
fn npy_bytes(dir: &Path, write: impl FnOnce(&Path)) -> Vec<u8> {
    let path = dir.join(".bench-tmp.npy");
    write(&path);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    bytes
}

fn generate(root: &Path) {
    let layout = DatasetLayout::new(root);
    for dir in [
        layout.joints_dir(),
        layout.features_dir(FeatureSet::Hml263),
        layout.texts_dir(),
    ] {
        std::fs::create_dir_all(dir).unwrap();
    }
    let mut clips = Vec::new();
    let mut features = Vec::new();
    for v in 0..DISTINCT {
        let f = features_263(&walk(FRAMES, v)).unwrap();
        let joints = recover_from_ric(&f).unwrap();
        clips.push((
            npy_bytes(root, |p| motion_npy::write_joints(p, &joints).unwrap()),
            npy_bytes(root, |p| motion_npy::write_features(p, &f).unwrap()),
        ));
        features.push(f);
    }
    let caption = Caption::whole(
        "a person walks forward",
        vec!["a/DET".into(), "person/NOUN".into(), "walk/VERB".into()],
    );
    let text = format!(
        "{}\n{}\n",
        format_caption_line(&caption),
        format_caption_line(&caption)
    );
    let ids: Vec<String> = (0..CLIPS).map(|i| format!("{i:06}")).collect();
    // Plain writes (no fsync): the benchmark measures checking, not writing.
    for (i, id) in ids.iter().enumerate() {
        let (j, f) = &clips[i % DISTINCT];
        std::fs::write(layout.joints(id), j).unwrap();
        std::fs::write(layout.features(FeatureSet::Hml263, id), f).unwrap();
        std::fs::write(layout.text(id), &text).unwrap();
    }
    let stats = FeatureStats::from_clips(&features).unwrap();
    let std: Vec<f32> = stats.std.iter().map(|s| s.max(1e-3)).collect();
    npy::write_f32(&layout.mean(FeatureSet::Hml263), &[263], &stats.mean).unwrap();
    npy::write_f32(&layout.std(FeatureSet::Hml263), &[263], &std).unwrap();
    let split = |range: std::ops::Range<usize>| ids[range].join("\n") + "\n";
    std::fs::write(layout.split(Split::Train), split(0..8000)).unwrap();
    std::fs::write(layout.split(Split::Val), split(8000..9000)).unwrap();
    std::fs::write(layout.split(Split::Test), split(9000..CLIPS)).unwrap();
    std::fs::write(layout.split(Split::All), split(0..CLIPS)).unwrap();
}

fn bench_check(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    generate(dir.path());
    let report = check_dataset(dir.path()).unwrap();
    assert!(
        report.is_ok(),
        "generated dataset has problems: {:?}",
        &report.problems[..report.problems.len().min(5)]
    );
    assert_eq!(report.clips, CLIPS);
    let mut group = c.benchmark_group("dataset_check");
    group.sample_size(10);
    group.bench_function("10000_clips", |b| {
        b.iter(|| check_dataset(std::hint::black_box(dir.path())).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench_check);
criterion_main!(benches);
