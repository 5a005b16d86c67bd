//! HumanML3D-layout directories: write with `DatasetWriter`, validate with `check_dataset`
//! (counts and every kind of problem), and read the train-time samples with the reference's
//! filtering (40 ≤ frames < 200, caption crops at 20 fps).

mod common;

use std::path::Path;

use common::motion::{walk, Walk};
use semboost_motion::dataset::{
    check_dataset, Caption, ClipFiles, Dataset, DatasetWriter, FeatureSet, FeatureStats, Split,
    TrainFilter,
};
use semboost_motion::features::Features;
use semboost_motion::features::{features_263, features_269, recover_from_ric};
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy;

/// 263 features of `frames` rows with a body (all-zero rows are refused as not a motion).
fn placeholder_features(frames: usize) -> Features {
    Features {
        dim: 263,
        data: vec![0.5; frames * 263],
    }
}

fn caption(text: &str, start: f64, end: f64) -> Caption {
    let tokens = text.split(' ').map(|w| format!("{w}/OTHER")).collect();
    Caption {
        text: text.into(),
        tokens,
        start,
        end,
    }
}

/// A complete small dataset: `n` walking clips with rotations and 269 features.
fn write_walks(root: &Path, n: usize) -> DatasetWriter {
    let writer = DatasetWriter::create(root).unwrap();
    let mut all263 = Vec::new();
    let mut all269 = Vec::new();
    let mut ids = Vec::new();
    for i in 0..n {
        let (joints, rots) = walk(&Walk {
            frames: 30 + 5 * i,
            heading: i as f32,
            ..Walk::default()
        });
        let f263 = features_263(&joints).unwrap();
        let f269 = features_269(&joints, &rots).unwrap();
        let recovered = recover_from_ric(&f263).unwrap();
        let id = format!("{i:06}");
        let captions = [
            caption("a person walks forward", 0.0, 0.0),
            caption("the person walks", 0.0, 0.5),
        ];
        writer
            .write_clip(
                &id,
                &ClipFiles {
                    joints: &recovered,
                    features: &f263,
                    rotations: Some(&rots[..f263.frames()]),
                    features_269: Some(&f269),
                    captions: &captions,
                },
            )
            .unwrap();
        all263.push(f263);
        all269.push(f269);
        ids.push(id);
    }
    writer
        .write_stats(
            FeatureSet::Hml263,
            &FeatureStats::from_clips(&all263).unwrap(),
        )
        .unwrap();
    writer
        .write_stats(
            FeatureSet::Rot269,
            &FeatureStats::from_clips(&all269).unwrap(),
        )
        .unwrap();
    writer.write_split(Split::Train, &ids[..n - 1]).unwrap();
    writer.write_split(Split::Val, &ids[n - 1..]).unwrap();
    writer.write_split(Split::Test, &ids[n - 1..]).unwrap();
    writer.write_split(Split::All, &ids).unwrap();
    writer
}

#[test]
fn a_clean_dataset_passes_with_correct_counts() {
    let dir = tempfile::tempdir().unwrap();
    write_walks(dir.path(), 3);
    let report = check_dataset(dir.path()).unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!(report.clips, 3);
    assert_eq!(report.captions, 6);
    // Frames 30, 35, 40 → 29 + 34 + 39 feature rows (= joint frames in HumanML3D's layout).
    assert_eq!(report.frames, 29 + 34 + 39);
    assert!((report.hours - 102.0 / 20.0 / 3600.0).abs() < 1e-12);
    assert!(report.has_rotations && report.has_269);
    assert_eq!(report.splits.len(), 4);
}

#[test]
fn every_problem_is_reported_with_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let writer = write_walks(root, 4);
    let layout = writer.layout().clone();
    std::fs::remove_file(layout.text("000000")).unwrap();
    // NaN can only reach the disk through another writer: patch the bytes.
    let path = layout.features(FeatureSet::Hml263, "000001");
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
    npy::write_f32(&layout.joints("000002"), &[5, 21, 3], &vec![0.0; 5 * 63]).unwrap();
    std::fs::write(layout.text("000003"), "no hashes here\n").unwrap();
    std::fs::write(layout.root.join("Std.npy"), b"broken").unwrap();
    motion_npy::write_features(
        &layout.features(FeatureSet::Hml263, "extra"),
        &placeholder_features(3),
    )
    .unwrap();

    let report = check_dataset(root).unwrap();
    let has = |file: &str, text: &str| {
        report
            .problems
            .iter()
            .any(|p| p.path.to_string_lossy().ends_with(file) && p.message.contains(text))
    };
    assert!(has("texts/000000.txt", "missing"), "{:#?}", report.problems);
    assert!(
        has("new_joint_vecs/000001.npy", "non-finite"),
        "{:#?}",
        report.problems
    );
    assert!(
        has("new_joints/000002.npy", "shape"),
        "{:#?}",
        report.problems
    );
    assert!(
        has("texts/000003.txt", "line 1") || has("texts/000003.txt", "fields"),
        "{:#?}",
        report.problems
    );
    assert!(has("Std.npy", "corrupt"), "{:#?}", report.problems);
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.message.contains("extra is in no split")),
        "{:#?}",
        report.problems
    );
    assert!(
        has("new_joints/extra.npy", "missing"),
        "{:#?}",
        report.problems
    );
    assert_eq!(report.clips, 5);
}

#[test]
fn missing_root_is_an_error_and_empty_dir_lists_problems() {
    semboost_motion::assert_err!(
        check_dataset(Path::new("/nonexistent/semboost/dataset")),
        Err(semboost_motion::dataset::DatasetError::Invalid { .. })
    );
    let dir = tempfile::tempdir().unwrap();
    let report = check_dataset(dir.path()).unwrap();
    assert_eq!(report.clips, 0);
    assert!(report
        .problems
        .iter()
        .any(|p| p.path.ends_with("train.txt")));
    assert!(report.problems.iter().any(|p| p.path.ends_with("Mean.npy")));
    assert!(report
        .problems
        .iter()
        .any(|p| p.path.ends_with("new_joints")));
}

/// Clips of the given lengths with zero features; captions as given.
fn write_lengths(root: &Path, clips: &[(&str, usize, Vec<Caption>)]) {
    let writer = DatasetWriter::create(root).unwrap();
    for (id, frames, captions) in clips {
        motion_npy::write_features(
            &writer.layout().features(FeatureSet::Hml263, id),
            &placeholder_features(*frames),
        )
        .unwrap();
        writer.write_captions(id, captions).unwrap();
    }
    let ids: Vec<&str> = clips.iter().map(|c| c.0).collect();
    writer.write_split(Split::Train, &ids).unwrap();
}

#[test]
fn training_set_follows_the_reference_filter() {
    let dir = tempfile::tempdir().unwrap();
    write_lengths(
        dir.path(),
        &[
            ("short", 39, vec![caption("too short", 0.0, 0.0)]),
            ("min", 40, vec![caption("just long enough", 0.0, 0.0)]),
            (
                "max",
                199,
                vec![
                    caption("whole", 0.0, 0.0),
                    caption("crop", 1.0, 4.0),
                    caption("tiny crop", 0.0, 1.0),
                ],
            ),
            ("long", 200, vec![caption("too long", 0.0, 0.0)]),
            // Only crop captions: no whole-clip sample, one crop 2.0..9.95 s = frames 40..199 (159).
            (
                "crops",
                199,
                vec![
                    caption("late part", 2.0, 9.95),
                    caption("beyond the end", 8.0, 20.0),
                ],
            ),
        ],
    );
    let set = Dataset::open(dir.path())
        .unwrap()
        .training_set(Split::Train, FeatureSet::Hml263, &TrainFilter::default())
        .unwrap();
    let mut names: Vec<(&str, usize)> = set
        .samples
        .iter()
        .map(|s| (s.name.as_str(), s.features.frames()))
        .collect();
    names.sort();
    assert_eq!(
        names,
        vec![("crops#0", 159), ("max", 199), ("max#1", 60), ("min", 40)]
    );
    let crop = set.samples.iter().find(|s| s.name == "crops#0").unwrap();
    assert_eq!(crop.start_frame, 40);
    assert_eq!(crop.captions[0].text, "late part");
    let whole = set.samples.iter().find(|s| s.name == "max").unwrap();
    assert_eq!(whole.captions.len(), 1);
    // Sorted by length, like the reference.
    assert!(set
        .samples
        .windows(2)
        .all(|w| w[0].features.frames() <= w[1].features.frames()));
    let skipped: Vec<&str> = set.skipped.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(skipped, vec!["short", "long"]);
}

#[test]
fn unreadable_clips_are_skipped_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    write_lengths(
        dir.path(),
        &[
            ("ok", 50, vec![caption("fine", 0.0, 0.0)]),
            ("wide", 50, vec![caption("x", 0.0, 0.0)]),
        ],
    );
    let ds = Dataset::open(dir.path()).unwrap();
    motion_npy::write_features(
        &ds.layout().features(FeatureSet::Hml263, "wide"),
        &Features::zeros(50, 100),
    )
    .unwrap();
    std::fs::write(ds.layout().split(Split::Train), "ok\nwide\nghost\n").unwrap();
    let set = ds
        .training_set(Split::Train, FeatureSet::Hml263, &TrainFilter::default())
        .unwrap();
    assert_eq!(set.samples.len(), 1);
    assert_eq!(set.skipped.len(), 2);
    assert!(set
        .skipped
        .iter()
        .any(|(id, why)| id == "wide" && why.contains("100 features")));
    assert!(set
        .skipped
        .iter()
        .any(|(id, why)| id == "ghost" && why.contains("ghost.npy")));
}

#[test]
fn readers_round_trip_what_the_writer_wrote() {
    let dir = tempfile::tempdir().unwrap();
    write_walks(dir.path(), 2);
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.split_ids(Split::All).unwrap(), vec!["000000", "000001"]);
    let caps = ds.captions("000000").unwrap();
    assert_eq!(caps[1], caption("the person walks", 0.0, 0.5));
    assert_eq!(ds.features(FeatureSet::Rot269, "000001").unwrap().dim, 269);
    assert_eq!(
        ds.rotations("000001").unwrap().len(),
        ds.joints("000001").unwrap().len()
    );
    // Mean.npy / Std.npy come back bit for bit as the statistics of the clips written.
    let stats = ds.stats(FeatureSet::Hml263).unwrap();
    let clips: Vec<Features> = ["000000", "000001"]
        .iter()
        .map(|id| ds.features(FeatureSet::Hml263, id).unwrap())
        .collect();
    assert_eq!(stats, FeatureStats::from_clips(&clips).unwrap());
    assert!(
        stats.std.iter().filter(|&&s| s > 1e-3).count() > 100,
        "a walk moves most features: the std must not be ~0 everywhere"
    );
    let mut f = clips[0].clone();
    let orig = f.clone();
    let safe = FeatureStats {
        mean: stats.mean.clone(),
        std: stats.std.iter().map(|&s| s.max(1e-6)).collect(),
    };
    safe.normalize(&mut f);
    for (t, row) in f.rows().enumerate() {
        for (c, &z) in row.iter().enumerate() {
            // One subtraction and one division: within 2 ulp of the f64 quotient.
            let want =
                (f64::from(orig.row(t)[c]) - f64::from(safe.mean[c])) / f64::from(safe.std[c]);
            let tolerance = 2.0 * f64::from(f32::EPSILON) * want.abs() + 1e-30;
            assert!(
                (f64::from(z) - want).abs() <= tolerance,
                "normalised ({t}, {c}): {z} vs {want}"
            );
        }
    }
    safe.denormalize(&mut f);
    for (i, (a, b)) in f.data.iter().zip(&orig.data).enumerate() {
        // x → (x − m)/s → ·s + m: four f32 roundings, each at most half an ulp of a value no
        // larger than |x| + |m|.
        let c = i % 263;
        let tolerance = 2.0 * f32::EPSILON * (b.abs() + safe.mean[c].abs());
        assert!((a - b).abs() <= tolerance, "round trip [{i}]: {a} vs {b}");
    }
}
