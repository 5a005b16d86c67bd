//! `semboost evaluator train` and `semboost eval` end to end on a tiny synthesized dataset with
//! the shipped demo model, plus their bad-input errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

#[path = "common/scratch.rs"]
mod scratch;

use semboost_eval::report::EvalReport;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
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
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A tiny enhanced dataset and an evaluator trained on it for a few steps, shared by the tests.
/// It lives in the scratch folder (`common/scratch.rs`): a `TempDir` here would never be dropped.
struct Fixture {
    data: PathBuf,
    evaluator: PathBuf,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = scratch::fresh_scratch_dir("eval_cli");
        let synth = dir.join("synth");
        let data = dir.join("enhanced");
        let evaluator = dir.join("evaluator");
        ok(semboost(&[
            "synth",
            "--out",
            s(&synth),
            "--clips",
            CLIPS,
            "--seed",
            "1",
        ]));
        ok(semboost(&[
            "enhance",
            "--dataset",
            s(&synth),
            "--out",
            s(&data),
        ]));
        let out = ok(semboost(&[
            "evaluator",
            "train",
            "--dataset",
            s(&data),
            "--out",
            s(&evaluator),
            "--steps",
            "3",
            "--batch-size",
            "8",
            "--width",
            "16",
            "--word-dim",
            "8",
            "--max-motion-length",
            "100",
            "--quiet",
        ]));
        assert!(String::from_utf8_lossy(&out.stdout).contains("not GloVe"));
        Fixture { data, evaluator }
    })
}

#[test]
fn evaluator_directory_has_every_file() {
    let f = fixture();
    for file in [
        "evaluator.json",
        "evaluator.bpk",
        "mean.npy",
        "std.npy",
        "word_features.json",
    ] {
        assert!(f.evaluator.join(file).is_file(), "missing {file}");
    }
    let parent = f.evaluator.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(parent)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary directories left: {leftovers:?}"
    );
}

#[test]
fn eval_writes_table_1_and_2_for_the_demo_model() {
    let f = fixture();
    let tmp = tempfile::tempdir().unwrap();
    let stem = tmp.path().join("report");
    let eval_demo = |stem: &Path| {
        ok(semboost(&[
            "eval",
            "--checkpoint",
            DEMO,
            "--name",
            "demo",
            "--evaluator",
            s(&f.evaluator),
            "--dataset",
            s(&f.data),
            "--replications",
            "2",
            "--steps",
            "2",
            "--out",
            s(stem),
            "--quiet",
        ]))
    };
    let out = eval_demo(&stem);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("| Method | R-Precision Top-1"),
        "{stdout}"
    );
    let report = EvalReport::read_json(&stem.with_extension("json")).unwrap();
    assert_eq!(report.settings.replications, 2);
    assert!(report.settings.clips >= 32);
    assert_eq!(report.models.len(), 1);
    let demo = &report.models[0];
    assert_eq!(demo.name, "demo");
    assert_eq!(demo.arch.as_deref(), Some("camd"));
    for row in [&report.real, demo] {
        let r = &row.r_precision;
        assert!(r[0].mean <= r[1].mean && r[1].mean <= r[2].mean && r[2].mean <= 1.0);
        assert!(row.fid.mean.is_finite() && row.fid.mean >= -1e-6);
        for status in [&row.ts, &row.hos, &row.lfs] {
            assert!((0.0..=1.0 + 1e-9).contains(&status.mean), "{status:?}");
        }
    }
    let md = std::fs::read_to_string(stem.with_extension("md")).unwrap();
    assert!(
        md.contains("| Real motion |") && md.contains("| demo |"),
        "{md}"
    );
    // Replications are seeded: the same command gives the same numbers.
    let again = tmp.path().join("again");
    eval_demo(&again);
    assert_eq!(
        EvalReport::read_json(&again.with_extension("json")).unwrap(),
        report
    );
}

#[test]
fn missing_and_mismatched_inputs_are_named() {
    let f = fixture();
    let tmp = tempfile::tempdir().unwrap();
    let stem = tmp.path().join("r");
    let base = |evaluator: &str, checkpoint: &str| {
        semboost(&[
            "eval",
            "--checkpoint",
            checkpoint,
            "--evaluator",
            evaluator,
            "--dataset",
            s(&f.data),
            "--replications",
            "1",
            "--steps",
            "1",
            "--out",
            s(&stem),
            "--quiet",
        ])
    };
    let nowhere = tmp.path().join("nowhere");
    fails_with(base(s(&nowhere), DEMO), "nowhere");
    fails_with(base(s(&f.evaluator), s(&nowhere)), "nowhere");
    // An evaluator whose statistics do not have the evaluator's 263 features.
    let broken = tmp.path().join("broken");
    std::fs::create_dir(&broken).unwrap();
    for entry in std::fs::read_dir(&f.evaluator).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), broken.join(entry.file_name())).unwrap();
    }
    semboost_motion::io::npy::write_f32(&broken.join("mean.npy"), &[10], &[0.0; 10]).unwrap();
    fails_with(base(s(&broken), DEMO), "10 features, but 263 are expected");
    assert!(
        !stem.with_extension("md").exists(),
        "no report after an error"
    );
    // Training needs the dataset's Mean/Std.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    fails_with(
        semboost(&[
            "evaluator",
            "train",
            "--dataset",
            s(&empty),
            "--out",
            s(&tmp.path().join("e")),
            "--steps",
            "1",
            "--quiet",
        ]),
        "Mean.npy",
    );
}
