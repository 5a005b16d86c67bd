//! `enhance_dataset`: streaming a HumanML3D-layout directory into an enhanced copy.

mod enhance_support;

use enhance_support::*;
use glam::Vec3;
use semboost_enhance::dataset::{
    enhance_dataset, DatasetEnhanceError, DatasetOptions, DescribeFrame,
};
use semboost_motion::dataset::check_dataset;
use semboost_motion::dataset::{
    parse_captions, Caption, ClipFiles, Dataset, DatasetWriter, FeatureSet, FeatureStats, Split,
};
use semboost_motion::features::{combine_263_and_rotations, features_263, layout_269};
use semboost_motion::io::motion_npy;

fn caption(text: &str, start: f64, end: f64) -> Caption {
    let tokens = text.split_whitespace().map(|w| format!("{w}/X")).collect();
    Caption {
        text: text.into(),
        tokens,
        start,
        end,
    }
}

/// Three clips with rotations and 269 features: walking north, walking east (with a timed
/// caption), standing.
fn write_source(root: &std::path::Path) {
    let writer = DatasetWriter::create(root).unwrap();
    let clips = [
        (
            "000001",
            Clip::walking(60, Vec3::Z),
            vec![
                caption("a man walks", 0.0, 0.0),
                caption("someone walks", 0.0, 0.0),
            ],
        ),
        (
            "000002",
            Clip::walking(80, Vec3::NEG_X),
            vec![
                caption("a person walks", 0.0, 0.0),
                caption("he walks briefly", 1.0, 1.3),
            ],
        ),
        (
            "000003",
            Clip::standing(50),
            vec![caption("a person stands", 0.0, 0.0)],
        ),
    ];
    for (id, clip, captions) in &clips {
        let joints = clip.joints();
        // Real features (not zeros), so a copy taken from the wrong clip, frame or file shows.
        let features = features_263(&joints).unwrap();
        let f269 = combine_263_and_rotations(&features, &clip.local);
        let files = ClipFiles {
            joints: &joints,
            features: &features,
            rotations: Some(&clip.local),
            features_269: Some(&f269),
            captions,
        };
        writer.write_clip(id, &files).unwrap();
    }
    for (set, dim) in [(FeatureSet::Hml263, 263), (FeatureSet::Rot269, 269)] {
        let stats = FeatureStats {
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
        };
        writer.write_stats(set, &stats).unwrap();
    }
    writer
        .write_split(Split::Train, &["000001", "000002"])
        .unwrap();
    writer.write_split(Split::Test, &["000003"]).unwrap();
    writer.write_split(Split::Val, &["000002"]).unwrap();
    let all = ["000001", "000002", "000003"];
    writer.write_split(Split::All, &all).unwrap();
}

fn read_texts(root: &std::path::Path, id: &str) -> Vec<Caption> {
    let text = std::fs::read_to_string(root.join("texts").join(format!("{id}.txt"))).unwrap();
    parse_captions(&text).unwrap()
}

#[test]
fn enhanced_copy_keeps_originals_first_and_adds_variants() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    let mut seen = Vec::new();
    let summary = enhance_dataset(&src, &out, &DatasetOptions::default(), |done, total, id| {
        seen.push((done, total, id.to_string()))
    })
    .unwrap();
    assert_eq!(seen.len(), 3);
    assert_eq!(seen.last().unwrap().0, 3);
    assert_eq!(summary.clips, 3);
    assert_eq!(summary.rotated_copies, 0);

    let lines = read_texts(&out, "000001");
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0], caption("a man walks", 0.0, 0.0));
    assert_eq!(lines[1], caption("someone walks", 0.0, 0.0));
    assert!(lines[2]
        .text
        .starts_with("a man walks. During the process, the person moves to the north"));
    assert!(lines[2].tokens.starts_with(&lines[0].tokens));
    assert!(lines[2].tokens.contains(&"north/NOUN".to_string()));

    // The timed caption is too short (6 frames) for one step: kept, not enhanced.
    let lines = read_texts(&out, "000002");
    assert_eq!(lines.len(), 3);
    assert!(lines[2].text.contains("the east"));
    assert_eq!(summary.captions_enhanced, 4);
    assert_eq!(summary.captions_unchanged, 1);
    assert!(summary
        .skipped
        .keys()
        .any(|k| k.contains("shorter than 10 frames")));
    assert!(summary.words_added["trajectory"] > 0);

    let dataset = Dataset::open(&out).unwrap();
    assert_eq!(
        dataset.split_ids(Split::Train).unwrap(),
        ["000001", "000002"]
    );
    assert_eq!(
        dataset.joints("000002").unwrap(),
        motion_npy::read_joints(&src.join("new_joints/000002.npy")).unwrap()
    );
    assert!(out.join("new_joint_rots/000001.npy").exists());
    assert!(out.join("Mean.npy").exists());
}

#[test]
fn rotated_copies_get_their_own_compass_words() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    let options = DatasetOptions {
        augment_rotations: true,
        ..DatasetOptions::default()
    };
    let summary = enhance_dataset(&src, &out, &options, |_, _, _| {}).unwrap();
    assert_eq!(summary.rotated_copies, 9);
    let words = [
        ("000001_rot90", "west"),
        ("000001_rot180", "south"),
        ("000001_rot270", "east"),
    ];
    for (id, word) in words {
        let lines = read_texts(&out, id);
        assert_eq!(lines[0].text, "a man walks");
        assert!(
            lines[2].text.contains(&format!("moves to the {word},")),
            "{id}: {}",
            lines[2].text
        );
    }
    let train = Dataset::open(&out)
        .unwrap()
        .split_ids(Split::Train)
        .unwrap();
    assert_eq!(
        &train[..4],
        ["000001", "000001_rot90", "000001_rot180", "000001_rot270"]
    );
    let test = Dataset::open(&out).unwrap().split_ids(Split::Test).unwrap();
    assert_eq!(test.len(), 4);

    // The 269 root slot carries the new heading; everything else is the source's.
    let dataset = Dataset::open(&out).unwrap();
    let source = dataset.features(FeatureSet::Rot269, "000001").unwrap();
    let turned = dataset
        .features(FeatureSet::Rot269, "000001_rot90")
        .unwrap();
    let root_slot = layout_269::ROT6D.start..layout_269::ROT6D.start + 6;
    assert_eq!(source.frames(), turned.frames());
    assert_ne!(
        source.row(0)[root_slot.clone()],
        turned.row(0)[root_slot.clone()]
    );
    assert_eq!(
        source.row(0)[root_slot.end..],
        turned.row(0)[root_slot.end..]
    );
    let report = check_dataset(&out).unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!(report.clips, 12);
    turned_copies_are_the_source_turned(&dataset);
}

/// Every rotated copy's joints are the source's turned about +Y by its angle (positions of a
/// few metres: f32 rotation error ≪ 1e-5 m), and its 263 features are the source's bit for bit,
/// which are also what the turned joints give (HumanML3D's features do not depend on heading).
fn turned_copies_are_the_source_turned(dataset: &Dataset) {
    let source = dataset.joints("000001").unwrap();
    let source_263 = dataset.features(FeatureSet::Hml263, "000001").unwrap();
    for degrees in [90u32, 180, 270] {
        let id = format!("000001_rot{degrees}");
        let turn = glam::Quat::from_rotation_y((degrees as f32).to_radians());
        let turned = dataset.joints(&id).unwrap();
        assert_eq!(turned.len(), source.len());
        for (t, (a, b)) in source.iter().zip(&turned).enumerate() {
            for (j, (p, q)) in a.iter().zip(b).enumerate() {
                let gap = (turn * *p - *q).length();
                assert!(
                    gap < 1e-5,
                    "{id} frame {t} joint {j}: {q} vs turned {}",
                    turn * *p
                );
            }
        }
        let copied = dataset.features(FeatureSet::Hml263, &id).unwrap();
        assert_eq!(copied, source_263, "{id}: 263 features");
        if degrees == 180 {
            // This clip faces exactly +Z; turned by 180° it faces exactly −Z, where HumanML3D's
            // qbetween (the root turned onto +Z) is undefined and features_263 refuses the clip.
            assert!(features_263(&turned).is_err_and(|e| e.to_string().contains("facing")));
            continue;
        }
        let recomputed = features_263(&turned).unwrap();
        let worst = recomputed
            .data
            .iter()
            .zip(&source_263.data)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        // Same motion, turned: the features agree up to f32 round-off of the turn.
        assert!(
            worst < 1e-4,
            "{id}: features of the turned joints differ by {worst}"
        );
    }
}

#[test]
fn copy_without_extensions_has_none() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    std::fs::remove_dir_all(src.join("new_joint_rots")).unwrap();
    std::fs::remove_dir_all(src.join("new_joint_vecs_269")).unwrap();
    let summary = enhance_dataset(&src, &out, &DatasetOptions::default(), |_, _, _| {}).unwrap();
    assert!(!out.join("new_joint_rots").exists());
    assert!(!out.join("new_joint_vecs_269").exists());
    assert_eq!(summary.notes["head: positions only (no new_joint_rots)"], 4);
    assert!(check_dataset(&out).unwrap().is_ok());
}

#[test]
fn head_rest_can_be_estimated_from_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    let options = DatasetOptions {
        estimate_head_rest: true,
        ..DatasetOptions::default()
    };
    let summary = enhance_dataset(&src, &out, &options, |_, _, _| {}).unwrap();
    // Every constructed clip holds its head at the T2M rest pose: the head bone points forward.
    let [x, y, z] = summary.head_rest_direction;
    assert!(
        (Vec3::new(x, y, z) - Vec3::Z).length() < 1e-4,
        "{x} {y} {z}"
    );
}

#[test]
fn bad_clip_is_an_error_and_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    std::fs::write(src.join("new_joints/000002.npy"), b"\x93NUMPY garbage").unwrap();
    let error = enhance_dataset(&src, &out, &DatasetOptions::default(), |_, _, _| {}).unwrap_err();
    assert!(error.to_string().contains("000002.npy"), "{error}");
    assert!(!out.exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, ["src"]);
}

#[test]
fn existing_output_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_source(&src);
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), b"mine").unwrap();
    let error = enhance_dataset(&src, &out, &DatasetOptions::default(), |_, _, _| {}).unwrap_err();
    assert!(matches!(error, DatasetEnhanceError::OutputExists(_)));
    assert_eq!(std::fs::read(out.join("keep.txt")).unwrap(), b"mine");
}

/// A dataset of one clip that walks east (world −X, facing it), then turns left and walks north.
fn write_turning_clip(root: &std::path::Path) {
    let writer = DatasetWriter::create(root).unwrap();
    let clip = Clip::walking(90, Vec3::NEG_X).then_walk(50, Vec3::Z);
    let joints = clip.joints();
    let features = features_263(&joints).unwrap();
    let f269 = combine_263_and_rotations(&features, &clip.local);
    let captions = [caption("a person walks and turns left", 0.0, 0.0)];
    let files = ClipFiles {
        joints: &joints,
        features: &features,
        rotations: Some(&clip.local),
        features_269: Some(&f269),
        captions: &captions,
    };
    writer.write_clip("000001", &files).unwrap();
    writer.write_split(Split::All, &["000001"]).unwrap();
    writer.write_split(Split::Train, &["000001"]).unwrap();
}

fn enhanced_caption(frame: DescribeFrame) -> String {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_turning_clip(&src);
    let options = DatasetOptions {
        frame,
        ..DatasetOptions::default()
    };
    enhance_dataset(&src, &out, &options, |_, _, _| {}).unwrap();
    let lines = Dataset::open(&out).unwrap().captions("000001").unwrap();
    assert_eq!(lines.len(), 2, "the original line and its enhanced variant");
    lines[1].text.clone()
}

/// Issue #37: a 263 model sees every clip canonicalised (frame 0 faces +Z), so a clip whose
/// first leg goes forward must be described as moving north in the captions it trains on,
/// whatever the world heading of the stored joints; the stored frame keeps the world words.
#[test]
fn captions_in_the_263_frame_call_the_first_leg_north() {
    let canonical = enhanced_caption(DescribeFrame::Features263);
    assert!(
        canonical.contains("moves to the north, then the west"),
        "{canonical}"
    );
    let world = enhanced_caption(DescribeFrame::Joints);
    assert!(
        world.contains("moves to the east, then the north"),
        "{world}"
    );
}

#[test]
fn rotated_copies_are_refused_in_the_263_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("src"), dir.path().join("out"));
    write_turning_clip(&src);
    let options = DatasetOptions {
        frame: DescribeFrame::Features263,
        augment_rotations: true,
        ..DatasetOptions::default()
    };
    let error = enhance_dataset(&src, &out, &options, |_, _, _| {}).unwrap_err();
    assert!(error.to_string().contains("rotated copies"), "{error}");
    assert!(!out.exists());
}
