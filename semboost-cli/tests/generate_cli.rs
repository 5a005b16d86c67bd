//! `semboost generate` with the shipped demo model: output formats, reproducibility, bad input.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
/// Few denoising steps keep the tests fast; the output format does not depend on them.
const STEPS: &str = "5";

fn generate(extra: &[&str]) -> Output {
    let mut args = vec!["generate", "--steps", STEPS, "--length", "40"];
    args.extend_from_slice(extra);
    Command::new(BIN)
        .args(&args)
        .output()
        .expect("run semboost")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "generate failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_string()
}

#[test]
fn writes_joints_bvh_and_gif_with_the_default_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let (npy, bvh, gif) = (
        path(tmp.path(), "m.npy"),
        path(tmp.path(), "m.bvh"),
        path(tmp.path(), "m.gif"),
    );
    ok(&generate(&[
        "--text",
        "a person walks forward",
        "--out",
        &npy,
        "--out",
        &bvh,
        "--out",
        &gif,
    ]));
    let joints = semboost_motion::io::motion_npy::read_joints(Path::new(&npy)).unwrap();
    assert_eq!(joints.len(), 40);
    let parsed = semboost_motion::bvh::read_bvh(Path::new(&bvh)).unwrap();
    assert_eq!(parsed.frames(), 40);
    // The BVH lands where the .npy's joints are. The root is written exactly (1e-4 cm digits);
    // the other joints carry what one bone length per bone forces on a generated motion, whose
    // bones change length from frame to frame (docs/bvh.md: ~1 cm on average).
    let imported = semboost_motion::bvh::import_bvh(&parsed, &Default::default())
        .unwrap()
        .joints;
    assert_eq!(imported.len(), joints.len());
    let mut sum = 0.0;
    for (t, (a, b)) in imported.iter().zip(&joints).enumerate() {
        let root = (a[0] - b[0]).length();
        assert!(root < 1e-3, "frame {t}: pelvis {} m from the .npy's", root);
        sum += a
            .iter()
            .zip(b)
            .map(|(p, q)| (*p - *q).length())
            .sum::<f32>();
    }
    let mean = sum / (joints.len() * joints[0].len()) as f32;
    assert!(mean < MEAN_BVH_RESIDUAL_M, "mean joint error {mean} m");
    assert!(std::fs::read(&gif).unwrap().starts_with(b"GIF8"));
}

/// Mean joint error of a generated motion's BVH against its joints (docs/bvh.md measures 9.2 mm
/// on a generated walk; a wrong channel order or root rule gives decimetres).
const MEAN_BVH_RESIDUAL_M: f32 = 0.02;

#[test]
fn same_seed_same_file_other_seed_other_file() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let out = path(tmp.path(), name);
        ok(&generate(&[
            "--text",
            "a person jumps",
            "--seed",
            seed,
            "--out",
            &out,
        ]));
        std::fs::read(out).unwrap()
    };
    let a = run("a.npy", "7");
    let b = run("b.npy", "7");
    let c = run("c.npy", "8");
    assert_eq!(a, b, "same seed gave different files");
    assert_ne!(a, c, "different seeds gave the same motion");
}

#[test]
fn several_samples_and_prompts_get_numbered_files() {
    let tmp = tempfile::tempdir().unwrap();
    let prompts = tmp.path().join("prompts.txt");
    std::fs::write(&prompts, "a person walks forward\n\na person waves\n").unwrap();
    let out = path(tmp.path(), "m.npy");
    ok(&generate(&[
        "--prompts",
        prompts.to_str().unwrap(),
        "--num-samples",
        "2",
        "--features",
        "--out",
        &out,
    ]));
    for k in 0..4 {
        let f =
            semboost_motion::io::motion_npy::read_features(&tmp.path().join(format!("m_{k}.npy")))
                .unwrap();
        assert_eq!((f.frames(), f.dim), (40, 263));
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = path(tmp.path(), "m.npy");
    let too_long = Command::new(BIN)
        .args([
            "generate",
            "--text",
            "a person walks",
            "--length",
            "100000",
            "--out",
            &out,
        ])
        .output()
        .unwrap();
    assert!(!too_long.status.success());
    assert!(
        stderr(&too_long).contains("maximum"),
        "{}",
        stderr(&too_long)
    );

    let empty = generate(&["--text", "   ", "--out", &out]);
    assert!(!empty.status.success());
    assert!(stderr(&empty).contains("empty"), "{}", stderr(&empty));

    let format = generate(&[
        "--text",
        "a person walks",
        "--out",
        &path(tmp.path(), "m.txt"),
    ]);
    assert!(!format.status.success());
    assert!(stderr(&format).contains("m.txt"), "{}", stderr(&format));
    assert!(!Path::new(&out).exists(), "no partial output");
}

#[test]
fn missing_checkpoint_files_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let copy = tmp.path().join("ckpt");
    std::fs::create_dir(&copy).unwrap();
    for entry in std::fs::read_dir(DEMO).unwrap() {
        let entry = entry.unwrap();
        if entry.file_name() != "tokenizer.json" && entry.path().is_file() {
            std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
        }
    }
    let out = path(tmp.path(), "m.npy");
    let res = generate(&[
        "--text",
        "a person walks",
        "--checkpoint",
        copy.to_str().unwrap(),
        "--out",
        &out,
    ]);
    assert!(!res.status.success());
    assert!(stderr(&res).contains("tokenizer.json"), "{}", stderr(&res));

    let missing = generate(&[
        "--text",
        "a person walks",
        "--checkpoint",
        &path(tmp.path(), "nope"),
        "--out",
        &out,
    ]);
    assert!(!missing.status.success());
    assert!(stderr(&missing).contains("nope"), "{}", stderr(&missing));
}

/// Statistics in the wrong unit (std × 1e30) would write joints at 1e30 m with exit 0: the
/// denormalised motion's box is checked before any file is written (issue #39).
#[test]
fn statistics_that_blow_the_motion_up_are_an_error_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model");
    std::fs::create_dir(&model).unwrap();
    for entry in std::fs::read_dir(DEMO).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), model.join(entry.file_name())).unwrap();
    }
    let std_path = model.join("std.npy");
    let std = semboost_motion::io::npy::read_array(&std_path).unwrap();
    let huge: Vec<f32> = std.data.iter().map(|s| s * 1e30).collect();
    semboost_motion::io::npy::write_f32(&std_path, &std.shape, &huge).unwrap();
    let out_path = path(tmp.path(), "walk.npy");
    let out = generate(&[
        "--text",
        "a person walks forward",
        "--checkpoint",
        model.to_str().unwrap(),
        "--out",
        &out_path,
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("std.npy") && err.contains("m box"), "{err}");
    assert!(!Path::new(&out_path).exists());
}

/// `--trajectory` (issue #40): sparse waypoints as NaN rows are met in the world; a file of the
/// wrong shape, an impossible path or a trajectory with several captions is refused naming it,
/// before anything is written.
#[test]
fn a_trajectory_places_the_motion_and_bad_ones_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("path.npy");
    let mut rows = vec![f32::NAN; 40 * 2];
    for (t, [x, z]) in [(0, [2.0, -1.0]), (20, [2.6, -0.2]), (39, [3.0, 0.8])] {
        rows[2 * t..2 * t + 2].copy_from_slice(&[x, z]);
    }
    semboost_motion::io::npy::write_f32_with_nan(&file, &[40, 2], &rows).unwrap();
    let out_npy = path(tmp.path(), "m.npy");
    let out = generate(&[
        "--text",
        "a person walks",
        "--trajectory",
        file.to_str().unwrap(),
        "--out",
        &out_npy,
    ]);
    ok(&out);
    assert!(
        stderr(&out).contains("control: 3 targets met"),
        "{}",
        stderr(&out)
    );
    let joints = semboost_motion::io::npy::read_array(Path::new(&out_npy)).unwrap();
    assert_eq!(joints.shape, [40, 22, 3]);
    for (t, [x, z]) in [(0, [2.0, -1.0]), (20, [2.6, -0.2]), (39, [3.0, 0.8])] {
        let p = &joints.data[t * 66..t * 66 + 3];
        assert!(
            (p[0] - x).abs() < 1e-3 && (p[2] - z).abs() < 1e-3,
            "frame {t}: {p:?}"
        );
    }

    let wide = tmp.path().join("wide.npy");
    semboost_motion::io::npy::write_f32(&wide, &[40, 4], &[0.0; 160]).unwrap();
    let fast = tmp.path().join("fast.npy");
    let mut sprint = vec![f32::NAN; 40 * 2];
    sprint[..2].copy_from_slice(&[0.0, 0.0]);
    sprint[2..4].copy_from_slice(&[0.0, 3.0]);
    semboost_motion::io::npy::write_f32_with_nan(&fast, &[40, 2], &sprint).unwrap();
    let refused = path(tmp.path(), "refused.npy");
    for (extra, expect) in [
        (vec!["--trajectory", wide.to_str().unwrap()], "wide.npy"),
        (
            vec!["--trajectory", fast.to_str().unwrap()],
            "60.0 m/s between its targets at frames 0 and 1",
        ),
        (
            vec!["--text", "a.|b.", "--trajectory", file.to_str().unwrap()],
            "apply to one caption at a time",
        ),
    ] {
        let mut args = vec!["--out", refused.as_str()];
        if !extra.contains(&"--text") {
            args.extend(["--text", "a person walks"]);
        }
        args.extend(extra.iter().copied());
        let out = generate(&args);
        assert!(!out.status.success(), "{extra:?} was accepted");
        assert!(stderr(&out).contains(expect), "{extra:?}: {}", stderr(&out));
        assert!(!Path::new(&refused).exists());
    }
}
