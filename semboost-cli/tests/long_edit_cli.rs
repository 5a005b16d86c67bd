//! `semboost generate` with several captions (DoubleTake long motions) and `semboost edit`
//! with the shipped demo model: outputs, the JSON report, reproducibility, and bad input
//! refused with a clear error and no file written.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
/// Few denoising steps keep the tests fast; layouts and masks do not depend on them.
const STEPS: &str = "4";
/// Kept features come back to within this after `edit` (issue #19).
const KEPT_TOLERANCE: f32 = 1e-4;

fn semboost(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run semboost")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "semboost failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails_with(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected a failure mentioning {needle:?}"
    );
    assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_string()
}

fn no_files(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(left.is_empty(), "bad input left files: {left:?}");
}

#[test]
fn long_motion_writes_every_format_and_a_report() {
    let tmp = tempfile::tempdir().unwrap();
    let (npy, gif, png, bvh, json) = (
        path(tmp.path(), "long.npy"),
        path(tmp.path(), "long.gif"),
        path(tmp.path(), "long.png"),
        path(tmp.path(), "long.bvh"),
        path(tmp.path(), "long.json"),
    );
    ok(&semboost(&[
        "generate",
        "--text",
        "a person walks forward.|a person turns left.|a person walks backward.",
        "--length",
        "120|100|120",
        "--steps",
        STEPS,
        "--out",
        &npy,
        "--out",
        &gif,
        "--out",
        &png,
        "--out",
        &bvh,
        "--json",
        &json,
    ]));
    let joints = semboost_motion::io::motion_npy::read_joints(Path::new(&npy)).unwrap();
    assert_eq!(joints.len(), 300);
    assert_eq!(
        semboost_motion::bvh::read_bvh(Path::new(&bvh))
            .unwrap()
            .frames(),
        300
    );
    assert!(std::fs::read(&gif).unwrap().starts_with(b"GIF8"));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["frames"], 300);
    assert_eq!(report["handshake"], 20);
    assert_eq!(report["blend"], 10);
    assert_eq!(report["segments"][1]["start"], 100);
    assert_eq!(report["segments"][1]["end"], 200);
    assert_eq!(report["seams"][1][0], 180);
    assert_eq!(report["second_take_kept"].as_array().map(Vec::len), Some(2));
    let names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with('.')),
        "temp files left: {names:?}"
    );
}

#[test]
fn repeated_text_and_seconds_are_the_same_request() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (path(tmp.path(), "a.npy"), path(tmp.path(), "b.npy"));
    ok(&semboost(&[
        "generate",
        "--text",
        "a person walks forward.|a person turns right.",
        "--length",
        "80|80",
        "--steps",
        STEPS,
        "--seed",
        "3",
        "--features",
        "--out",
        &a,
    ]));
    ok(&semboost(&[
        "generate",
        "--text",
        "a person walks forward.",
        "--text",
        "a person turns right.",
        "--seconds",
        "4|4",
        "--steps",
        STEPS,
        "--seed",
        "3",
        "--features",
        "--out",
        &b,
    ]));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let f = semboost_motion::io::motion_npy::read_features(Path::new(&a)).unwrap();
    assert_eq!((f.frames(), f.dim), (140, 263));
}

#[test]
fn json_without_a_path_prints_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(tmp.path(), "m.npy");
    let stdout = ok(&semboost(&[
        "generate",
        "--text",
        "a person walks forward.|a person turns left.",
        "--length",
        "90|90",
        "--handshake",
        "15",
        "--blend",
        "5",
        "--steps",
        STEPS,
        "--out",
        &out,
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["frames"], 165);
    assert_eq!(report["handshake"], 15);
    assert_eq!(report["seams"][0], serde_json::json!([75, 90]));
}

#[test]
fn bad_long_motion_requests_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(tmp.path(), "m.npy");
    let run = |text: &str, length: &str| {
        semboost(&[
            "generate", "--text", text, "--length", length, "--steps", STEPS, "--out", &out,
        ])
    };
    fails_with(
        &run("A walk.|A turn.|A walk.", "120|100"),
        "2 values but there are 3 captions",
    );
    fails_with(
        &run("A walk.|A turn.", "120|100|120"),
        "3 values but there are 2 captions",
    );
    fails_with(&run("A walk.|A turn.", "120|0"), "segment 2 has length 0");
    fails_with(
        &run("A walk.|A turn.", "120|-40"),
        "segment 2 has length -40",
    );
    fails_with(
        &run("A walk.|A turn.", "120|200"),
        "at most the model's window",
    );
    fails_with(
        &run("A walk.||A turn.", "120|100|120"),
        "caption 2 of 3 is empty",
    );
    let story = vec!["A walk."; 65].join("|");
    let lengths = vec!["100"; 65].join("|");
    fails_with(&run(&story, &lengths), "1..=64 segments");
    fails_with(
        &semboost(&[
            "generate", "--text", "A walk.", "--blend", "3", "--out", &out,
        ]),
        "apply to long motions",
    );
    no_files(tmp.path());
}

/// A 100-frame walk as features, the input of the edits.
fn walk_features(dir: &Path) -> String {
    let input = path(dir, "walk.npy");
    ok(&semboost(&[
        "generate",
        "--text",
        "a person walks forward",
        "--length",
        "100",
        "--steps",
        STEPS,
        "--features",
        "--out",
        &input,
    ]));
    input
}

#[test]
fn edit_keeps_frames_and_joints_within_tolerance() {
    let tmp = tempfile::tempdir().unwrap();
    let input = walk_features(tmp.path());
    let known = semboost_motion::io::motion_npy::read_features(Path::new(&input)).unwrap();
    let frames_out = path(tmp.path(), "between.npy");
    ok(&semboost(&[
        "edit",
        "--input",
        &input,
        "--keep-frames",
        "0-30,70-100",
        "--text",
        "a person turns left",
        "--steps",
        STEPS,
        "--features",
        "--out",
        &frames_out,
        "--out",
        &path(tmp.path(), "b.png"),
    ]));
    let edited = semboost_motion::io::motion_npy::read_features(Path::new(&frames_out)).unwrap();
    assert_eq!(edited.frames(), 100);
    for t in (0..30).chain(70..100) {
        let d = max_diff(edited.row(t), known.row(t));
        assert!(d <= KEPT_TOLERANCE, "kept frame {t} changed by {d}");
    }
    assert!((30..70).any(|t| max_diff(edited.row(t), known.row(t)) > 1e-2));

    let joints_out = path(tmp.path(), "upper.npy");
    ok(&semboost(&[
        "edit",
        "--input",
        &input,
        "--keep-joints",
        "lower-body",
        "--text",
        "a person waves his right hand",
        "--steps",
        STEPS,
        "--features",
        "--out",
        &joints_out,
    ]));
    let edited = semboost_motion::io::motion_npy::read_features(Path::new(&joints_out)).unwrap();
    let cols = semboost_motion::features::JointSet::lower_body()
        .feature_columns(263)
        .unwrap();
    for t in 0..100 {
        for (c, kept) in cols.iter().enumerate() {
            if *kept {
                let d = (edited.row(t)[c] - known.row(t)[c]).abs();
                assert!(
                    d <= KEPT_TOLERANCE,
                    "kept column {c} of frame {t} changed by {d}"
                );
            }
        }
    }
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn edit_is_reproducible_and_takes_joints_and_bvh() {
    let tmp = tempfile::tempdir().unwrap();
    let input = walk_features(tmp.path());
    let bvh = path(tmp.path(), "walk.bvh");
    let joints = path(tmp.path(), "walk_joints.npy");
    ok(&semboost(&[
        "bvh",
        "export",
        "--features",
        &input,
        "--out",
        &bvh,
    ]));
    ok(&semboost(&[
        "joints",
        "--features",
        &input,
        "--out",
        &joints,
    ]));
    let run = |src: &str, name: &str, seed: &str| {
        let out = path(tmp.path(), name);
        ok(&semboost(&[
            "edit",
            "--input",
            src,
            "--keep-frames",
            "0-40",
            "--text",
            "a person turns right",
            "--steps",
            STEPS,
            "--seed",
            seed,
            "--out",
            &out,
        ]));
        std::fs::read(out).unwrap()
    };
    assert_eq!(run(&input, "a.npy", "2"), run(&input, "b.npy", "2"));
    assert_ne!(run(&input, "a.npy", "2"), run(&input, "c.npy", "9"));
    // Joints and BVH come back with their frame count, in their world, kept frames where they
    // were (issue #40).
    let bvh_joints = {
        let file = semboost_motion::bvh::read_bvh(Path::new(&bvh)).unwrap();
        semboost_motion::bvh::import_bvh(&file, &Default::default())
            .unwrap()
            .joints
    };
    let npy_joints = read_joints(Path::new(&joints));
    for (src, name, original) in [
        (&bvh, "d.npy", &bvh_joints),
        (&joints, "e.npy", &npy_joints),
    ] {
        run(src, name, "2");
        let edited = read_joints(&tmp.path().join(name));
        assert_eq!(edited.len(), original.len(), "{name}: frame count");
        let kept = largest_distance(&edited, original, 0..40, &[true; 22]);
        assert!(kept <= 1e-3, "{name}: kept frames moved by {kept} m");
        let free = largest_distance(&edited, original, 50..original.len(), &[true; 22]);
        assert!(free > 1e-2, "{name}: nothing was regenerated");
    }
    // Body-part editing keeps the kept joints in the world too.
    let out = path(tmp.path(), "legs.npy");
    ok(&semboost(&[
        "edit",
        "--input",
        &joints,
        "--keep-joints",
        "lower-body",
        "--text",
        "a person waves his right hand",
        "--steps",
        STEPS,
        "--out",
        &out,
    ]));
    let edited = read_joints(Path::new(&out));
    let legs = semboost_motion::features::JointSet::lower_body().0;
    let kept = largest_distance(&edited, &npy_joints, 0..npy_joints.len(), &legs);
    assert!(kept <= 1e-3, "kept legs moved by {kept} m");
}

fn read_joints(path: &Path) -> Vec<[glam::Vec3; 22]> {
    let array = semboost_motion::io::npy::read_array(path).unwrap();
    semboost_motion::io::motion_npy::joints_from_flat(&array.data)
}

/// Largest distance between `a` and `b` over `frames` and the flagged joints.
fn largest_distance(
    a: &[[glam::Vec3; 22]],
    b: &[[glam::Vec3; 22]],
    frames: std::ops::Range<usize>,
    joints: &[bool; 22],
) -> f32 {
    frames
        .flat_map(|t| (0..22).filter(|&j| joints[j]).map(move |j| (t, j)))
        .map(|(t, j)| (a[t][j] - b[t][j]).length())
        .fold(0.0, f32::max)
}

#[test]
fn bad_edits_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let input = walk_features(tmp.path());
    let outdir = tmp.path().join("out");
    std::fs::create_dir(&outdir).unwrap();
    let out = path(&outdir, "e.npy");
    let edit = |extra: &[&str]| {
        let mut args = vec![
            "edit",
            "--input",
            &input,
            "--text",
            "a person waves",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        semboost(&args)
    };
    fails_with(
        &edit(&["--keep-frames", "0-40,90-120"]),
        "outside the input's frames 0-100",
    );
    fails_with(
        &edit(&["--keep-frames", "0-100"]),
        "nothing left to generate",
    );
    fails_with(&edit(&["--keep-frames", "50-20"]), "START < END");
    fails_with(
        &edit(&["--keep-joints", "left_tail"]),
        "unknown joint \"left_tail\"",
    );
    fails_with(&edit(&[]), "nothing to keep");
    let wide = path(tmp.path(), "wide.npy");
    let f = semboost_motion::features::Features::zeros(50, 269);
    semboost_motion::io::motion_npy::write_features(Path::new(&wide), &f).unwrap();
    fails_with(
        &semboost(&[
            "edit",
            "--input",
            &wide,
            "--keep-frames",
            "0-10",
            "--text",
            "a person waves",
            "--out",
            &out,
        ]),
        "269 wide but the checkpoint's are 263 wide",
    );
    no_files(&outdir);
}
