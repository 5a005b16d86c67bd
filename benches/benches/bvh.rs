//! BVH write and read speed in MB/s (issue #4): a 199-frame synthetic clip, exported from its
//! rotations (`bvh/write`), parsed (`bvh/parse`) and parsed + imported to 22 joints with fitted
//! rotations (`bvh/parse_import`). Throughput is the file size.
//!
//! Run: `cargo bench -p semboost-benches --bench bvh`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use semboost_motion::bvh::{
    bvh_from_rotations, import_bvh, parse_bvh, write_bvh, ExportUnits, ImportOptions,
};
use semboost_motion::skeleton::TARGET_OFFSETS;
use semboost_synth::generate_clip;

fn longest_clip() -> semboost_synth::SynthClip {
    (0..40)
        .map(|i| generate_clip(3, i))
        .max_by_key(|c| c.joints.len())
        .expect("clips")
}

fn bench_bvh(c: &mut Criterion) {
    let clip = longest_clip();
    let bvh = bvh_from_rotations(
        &clip.rotations,
        &clip.root,
        &TARGET_OFFSETS,
        20.0,
        ExportUnits::Centimetres,
    );
    let mut text = Vec::new();
    write_bvh(&mut text, &bvh).expect("in-memory write");
    let text = String::from_utf8(text).expect("utf-8");
    let mut group = c.benchmark_group("bvh");
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("write", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(text.len());
            write_bvh(&mut out, &bvh).expect("in-memory write");
            out
        })
    });
    group.bench_function("parse", |b| b.iter(|| parse_bvh(&text).expect("parses")));
    group.bench_function("parse_import", |b| {
        b.iter(|| {
            let parsed = parse_bvh(&text).expect("parses");
            import_bvh(&parsed, &ImportOptions::default()).expect("imports")
        })
    });
    group.finish();
}

criterion_group!(benches, bench_bvh);
criterion_main!(benches);
