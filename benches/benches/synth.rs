//! Procedural dataset throughput (issue #4 target: 10,000 clips in under a minute).
//!
//! `synth/generate_clip`: one clip's motion and captions (clips/s = 1 / time);
//! `synth/write_dataset_200`: 200 clips with 263/269 features and every file written, all
//! cores (clips/s = 200 / time).
//!
//! Run: `cargo bench -p semboost-benches --bench synth`.

use std::sync::atomic::AtomicBool;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use semboost_synth::{generate_clip, write_dataset, SynthConfig};

fn bench_synth(c: &mut Criterion) {
    let mut group = c.benchmark_group("synth");
    group.throughput(Throughput::Elements(1));
    let mut i = 0u64;
    group.bench_function("generate_clip", |b| {
        b.iter(|| {
            i += 1;
            generate_clip(7, i % 1000)
        })
    });
    let clips = 200;
    group.throughput(Throughput::Elements(clips as u64));
    group.sample_size(10);
    group.bench_function("write_dataset_200", |b| {
        b.iter(|| {
            let dir = tempfile::tempdir().expect("temp dir");
            let config = SynthConfig {
                clips,
                seed: 1,
                threads: 0,
            };
            write_dataset(dir.path(), &config, &|_| {}, &AtomicBool::new(false))
                .expect("dataset written")
        })
    });
    group.finish();
}

criterion_group!(benches, bench_synth);
criterion_main!(benches);
