//! `semboost eval` with the official T2M evaluator's files (text-to-motion's
//! `checkpoints/t2m` layout and `glove/`, in their torch.save / numpy / pickle formats, from
//! `testdata/t2m_evaluator/`) on a tiny synthesized HumanML3D-layout dataset whose `texts/*.txt`
//! lines carry `word/POS` tokens; and its errors for missing or broken official files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

#[path = "common/scratch.rs"]
mod scratch;

use semboost_eval::report::EvalReport;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
const OFFICIAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../testdata/t2m_evaluator");
/// Enough clips for a test split of ≥ 32 samples (one R-precision batch) after the length filter.
const CLIPS: &str = "300";

fn semboost(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run semboost")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "semboost failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn fails_with(out: Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected a failure mentioning {needle:?}"
    );
    assert!(stderr.contains(needle), "stderr lacks {needle:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn t2m() -> PathBuf {
    Path::new(OFFICIAL).join("checkpoints/t2m")
}

/// The synthesized dataset, shared by the tests (in the scratch folder: see `common/scratch.rs`).
fn dataset() -> &'static Path {
    static DATA: OnceLock<PathBuf> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = scratch::fresh_scratch_dir("official_eval_cli");
        let data = dir.join("synth");
        ok(semboost(&[
            "synth",
            "--out",
            s(&data),
            "--clips",
            CLIPS,
            "--seed",
            "1",
        ]));
        data
    })
}

fn eval(evaluator: &Path, extra: &[&str], stem: &Path) -> Output {
    let mut args = vec![
        "eval",
        "--checkpoint",
        DEMO,
        "--name",
        "demo",
        "--evaluator",
        s(evaluator),
        "--dataset",
        s(dataset()),
        "--replications",
        "2",
        "--steps",
        "2",
        "--out",
        s(stem),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    semboost(&args)
}

#[test]
fn eval_runs_with_the_official_evaluator_files() {
    // The synthesized captions carry POS tags, as HumanML3D's lines do.
    let first_text = std::fs::read_dir(dataset().join("texts"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let line = std::fs::read_to_string(first_text).unwrap();
    let tokens = line.split('#').nth(1).unwrap();
    assert!(
        tokens.split(' ').all(|t| t.contains('/')) && tokens.contains("/VERB"),
        "{line}"
    );

    let tmp = tempfile::tempdir().unwrap();
    let stem = tmp.path().join("report");
    let out = ok(eval(&t2m(), &[], &stem));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("| Method | R-Precision Top-1"),
        "{stdout}"
    );
    let report = EvalReport::read_json(&stem.with_extension("json")).unwrap();
    assert!(
        report.settings.evaluator.contains("official T2M evaluator")
            && report.settings.evaluator.contains("GloVe"),
        "{}",
        report.settings.evaluator
    );
    assert!(report.settings.clips >= 32);
    for row in [&report.real, &report.models[0]] {
        let r = &row.r_precision;
        assert!(r[0].mean <= r[1].mean && r[1].mean <= r[2].mean && r[2].mean <= 1.0);
        assert!(row.fid.mean.is_finite() && row.fid.mean >= -1e-6);
        assert!(row.mm_dist.mean.is_finite() && row.diversity.mean.is_finite());
    }
    assert!(stem.with_extension("md").is_file());
}

#[test]
fn glove_flag_and_missing_official_files() {
    let tmp = tempfile::tempdir().unwrap();
    let stem = tmp.path().join("r");
    // The layout without its glove/ folder: found with --glove, an error naming it without.
    let t2m = tmp.path().join("checkpoints/t2m");
    for sub in ["text_mot_match/model", "Comp_v6_KLD01/meta"] {
        std::fs::create_dir_all(t2m.join(sub)).unwrap();
    }
    for file in [
        "text_mot_match/model/finest.tar",
        "Comp_v6_KLD01/meta/mean.npy",
        "Comp_v6_KLD01/meta/std.npy",
    ] {
        std::fs::copy(t2m_dir_file(file), t2m.join(file)).unwrap();
    }
    fails_with(eval(&t2m, &[], &stem), "our_vab_data.npy");
    let glove = Path::new(OFFICIAL).join("glove");
    fails_with(
        eval(&t2m, &["--glove", s(&tmp.path().join("none"))], &stem),
        "none/our_vab_data.npy",
    );
    assert!(
        !stem.with_extension("md").exists(),
        "no report after an error"
    );
    // Without finest.tar: its path in the reference layout is named.
    std::fs::remove_file(t2m.join("text_mot_match/model/finest.tar")).unwrap();
    fails_with(
        eval(&t2m, &["--glove", s(&glove)], &stem),
        "text_mot_match/model/finest.tar",
    );
    // A truncated finest.tar.
    let bytes = std::fs::read(t2m_dir_file("text_mot_match/model/finest.tar")).unwrap();
    std::fs::write(
        t2m.join("text_mot_match/model/finest.tar"),
        &bytes[..bytes.len() / 3],
    )
    .unwrap();
    fails_with(eval(&t2m, &["--glove", s(&glove)], &stem), "finest.tar");
    assert!(
        !stem.with_extension("md").exists(),
        "no report after an error"
    );
}

fn t2m_dir_file(file: &str) -> PathBuf {
    t2m().join(file)
}
