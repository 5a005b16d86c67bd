//! `semboost train`: the CI smoke config learns, a SIGKILLed run resumed with `--resume`
//! repeats the uninterrupted run's losses exactly, bad configs and NaN losses stop clearly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

#[path = "common/dataset.rs"]
mod dataset;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/smoke.toml");
/// Give up waiting for the killed run after this long (it needs a few seconds).
const KILL_WAIT: Duration = Duration::from_secs(120);

fn semboost(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run semboost")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "semboost failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// (step, loss) of every log line.
fn losses(run: &Path) -> Vec<(u64, f32)> {
    let text = std::fs::read_to_string(run.join("log.jsonl")).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .map(|v| {
            (
                v["step"].as_u64().unwrap(),
                v["loss"].as_f64().unwrap() as f32,
            )
        })
        .collect()
}

/// A small enhanced dataset (24 clips, seed 3).
fn dataset(root: &Path) -> PathBuf {
    dataset::enhanced_dataset(BIN, root, 24, 3)
}

/// The smoke config with `[data] dir` = `data` and some `[train]`/`[run]` values replaced.
fn config(dir: &Path, data: &Path, max_steps: u64, checkpoint_every: u64, lr: &str) -> PathBuf {
    let text = std::fs::read_to_string(SMOKE).unwrap();
    let text = text
        .lines()
        .map(|l| {
            if l.starts_with("synth =") {
                format!("dir = {:?}", data.to_str().unwrap())
            } else if l.starts_with("max_steps =") {
                format!("max_steps = {max_steps}")
            } else if l.starts_with("checkpoint_every =") {
                format!("checkpoint_every = {checkpoint_every}")
            } else if l.starts_with("lr =") {
                format!("lr = {{ lr = {lr}, warmup_steps = 2, cycle_steps = 50 }}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let path = dir.join(format!("run-{max_steps}-{checkpoint_every}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Today's smoke losses (testdata/train/smoke_losses.json, its README row says how they were made).
const GOLDEN_LOSSES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/train/smoke_losses.json"
);
/// Step 1 is the initial weights' forward pass: only kernel rounding may differ.
const FIRST_STEP_RTOL: f32 = 1e-4;
/// Later steps compound rounding through AdamW (bit-identical on the machine that made the file,
/// release or test build); a changed data order, dropout draw or gradient moves the per-batch
/// losses by 10–50 %.
const LATER_STEPS_RTOL: f32 = 1e-2;

/// The same seed gives today's loss curve: what a faster training step must keep (issue #21).
fn assert_matches_golden_losses(log: &[(u64, f32)]) {
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(GOLDEN_LOSSES).unwrap()).unwrap();
    let golden: Vec<f32> = golden["loss"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(golden.len(), log.len());
    for (&(step, loss), want) in log.iter().zip(golden) {
        let rtol = if step == 1 {
            FIRST_STEP_RTOL
        } else {
            LATER_STEPS_RTOL
        };
        assert!(
            (loss - want).abs() <= rtol * want.abs(),
            "step {step}: loss {loss} vs today's {want} (rtol {rtol})"
        );
    }
}

/// Last quarter's mean loss over the first quarter's, at most, for the smoke run to count as
/// learning.
const LEARNED_RATIO: f32 = 0.8;

fn mean(values: &[(u64, f32)]) -> f32 {
    values.iter().map(|v| v.1).sum::<f32>() / values.len() as f32
}

#[test]
fn smoke_config_loss_decreases() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("smoke");
    ok(&semboost(&[
        "train",
        "--config",
        SMOKE,
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]));
    let log = losses(&run);
    // smoke.toml: 60 steps, a log line per step, a checkpoint every 20.
    assert_eq!(
        log.iter().map(|l| l.0).collect::<Vec<_>>(),
        (1..=60).collect::<Vec<u64>>()
    );
    let window = log.len() / 4;
    let (first, last) = (mean(&log[..window]), mean(&log[log.len() - window..]));
    // The smoke run learns: ≈ 0.65 of the first quarter's loss by the last one on the machines
    // it was tried on; 0.8 leaves room for other CPUs' rounding, and a run that does not learn
    // (or a drifting one) stays near 1.
    assert!(
        last < LEARNED_RATIO * first,
        "loss did not fall enough: first quarter {first}, last quarter {last}"
    );
    assert_matches_golden_losses(&log);
    // best/ is the checkpoint with the lowest mean loss over its 20 steps.
    let means: Vec<(u64, f32)> = log
        .chunks(20)
        .map(|c| (c[c.len() - 1].0, mean(c)))
        .collect();
    let &(best_step, best_mean) = means.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("best/meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["step"].as_u64(), Some(best_step), "means {means:?}");
    let kept_mean = meta["mean_loss"].as_f64().unwrap() as f32;
    // The log prints each loss as f32; the trainer sums the same values.
    assert!(
        (kept_mean - best_mean).abs() <= 1e-5 * best_mean,
        "best mean loss {kept_mean} vs {best_mean} from the log"
    );
    let best = run.join("best");
    for file in [
        "config.toml",
        "model.bpk",
        "ema.bpk",
        "tokenizer.json",
        "mean.npy",
        "std.npy",
        "meta.json",
    ] {
        assert!(best.join(file).is_file(), "best/ lacks {file}");
    }
}

#[test]
fn killed_run_resumes_with_the_same_losses() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    let config = config(tmp.path(), &data, 40, 8, "2e-3");
    let config = config.to_str().unwrap();
    let straight = tmp.path().join("straight");
    ok(&semboost(&[
        "train",
        "--config",
        config,
        "--out",
        straight.to_str().unwrap(),
        "--quiet",
    ]));
    let expected = losses(&straight);
    assert_eq!(expected.len(), 40);

    let killed = tmp.path().join("killed");
    let mut child = Command::new(BIN)
        .args([
            "train",
            "--config",
            config,
            "--out",
            killed.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    // Kill between checkpoints: after step 8's checkpoint, before step 16's.
    while losses(&killed).last().is_none_or(|l| l.0 < 11) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(start.elapsed() < KILL_WAIT, "the run made no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let logged_before = losses(&killed).len();
    assert!(logged_before < 40, "the run finished before the kill");
    // What a kill during a checkpoint write leaves (the killed pid is gone now): `--resume`
    // removes it (issue #39), and no later run would otherwise.
    let stale = killed
        .join("checkpoints")
        .join(format!(".step-00000016.tmp-{}", child.id()));
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("ema.bpk"), b"half").unwrap();

    ok(&semboost(&[
        "train",
        "--config",
        config,
        "--out",
        killed.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]));
    assert!(
        !stale.exists(),
        "the killed run's temporary checkpoint is still there"
    );
    let resumed = losses(&killed);
    assert_eq!(resumed.len(), 40, "{resumed:?}");
    for (a, b) in expected.iter().zip(&resumed) {
        assert_eq!(a.0, b.0);
        assert_eq!(
            a.1.to_bits(),
            b.1.to_bits(),
            "step {}: {} uninterrupted vs {} resumed",
            a.0,
            a.1,
            b.1
        );
    }
}

/// Ctrl-C stops `train` after the step in progress with a checkpoint, says where, and exits
/// non-zero (issue #39: it exited 0 with "done").
#[cfg(unix)]
#[test]
fn ctrl_c_stops_training_with_a_checkpoint_and_a_failure_status() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    let config = config(tmp.path(), &data, 100_000, 1000, "2e-3");
    let run = tmp.path().join("run");
    let child = Command::new(BIN)
        .args([
            "train",
            "--config",
            config.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while losses(&run).len() < 3 {
        assert!(start.elapsed() < KILL_WAIT, "the run made no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    // SAFETY: a signal to our own child process, which has not been waited for yet.
    let sent = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(sent, 0, "{}", std::io::Error::last_os_error());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted at step"), "{stderr}");
    assert!(stderr.contains("--resume continues"), "{stderr}");
    let checkpoints: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .collect();
    assert_eq!(checkpoints.len(), 1, "one checkpoint at the stop");
}

#[test]
fn unknown_config_keys_are_rejected_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(SMOKE)
        .unwrap()
        .replace("batch_size = 8", "batch_size = 8\nlearning_rate = 1.0");
    let path = tmp.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = semboost(&["train", "--config", path.to_str().unwrap(), "--quiet"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("learning_rate") && err.contains("bad.toml"),
        "{err}"
    );
}

#[test]
fn resume_without_a_checkpoint_and_rerun_over_one_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("empty");
    let out = semboost(&[
        "train",
        "--config",
        SMOKE,
        "--out",
        run.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no checkpoint"));
    assert!(
        !run.join("checkpoints").exists(),
        "a failed --resume started a run"
    );

    // A finished run, then the same --out again without --resume: refused, run untouched.
    let done = tmp.path().join("done");
    let train = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--config",
            SMOKE,
            "--out",
            done.to_str().unwrap(),
            "--quiet",
        ];
        args.extend_from_slice(extra);
        semboost(&args)
    };
    ok(&train(&[]));
    let log_before = std::fs::read(done.join("log.jsonl")).unwrap();
    let out = train(&[]);
    assert!(
        !out.status.success(),
        "a second run over a finished one must fail"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("already holds a checkpoint") && err.contains("--resume"),
        "{err}"
    );
    assert_eq!(std::fs::read(done.join("log.jsonl")).unwrap(), log_before);
}

#[test]
fn nan_loss_stops_with_the_step_and_keeps_the_last_good_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    // A learning rate of 1e30 turns every weight into ~1e30 after one AdamW step, so the next
    // forward overflows.
    let config = config(tmp.path(), &data, 20, 1, "1e30");
    let run = tmp.path().join("nan");
    let out = semboost(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!out.status.success(), "a diverging run must fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("non-finite") && err.contains("step"), "{err}");
    assert!(err.contains("last good checkpoint"), "{err}");
    // checkpoint_every = 1: the kept checkpoints are the steps before the failing one.
    let failed_at: u64 = err
        .split("training step ")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step number in {err}"));
    let mut kept: Vec<String> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    kept.sort();
    assert_eq!(
        kept.last(),
        Some(&format!("step-{:08}", failed_at - 1)),
        "kept {kept:?}, failed at step {failed_at}: {err}"
    );
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            run.join("checkpoints")
                .join(kept.last().unwrap())
                .join("meta.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert!(meta["loss"].as_f64().unwrap().is_finite());
}

#[test]
fn init_from_fine_tunes_a_checkpoints_weights_in_a_new_run() {
    let tmp = tempfile::tempdir().unwrap();
    let train = |out: &Path, config: &str, extra: &[&str]| {
        let mut args = vec!["train", "--config", config, "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        args.push("--quiet");
        semboost(&args)
    };
    let base = tmp.path().join("base");
    ok(&train(&base, SMOKE, &[]));
    let best = base.join("best");
    let tuned = tmp.path().join("tuned");
    ok(&train(
        &tuned,
        SMOKE,
        &["--init-from", best.to_str().unwrap()],
    ));
    // Same seed, so the same batches: started from trained weights, the new run's first steps
    // already lose less than the base run's first steps did.
    let (base_log, tuned_log) = (losses(&base), losses(&tuned));
    assert_eq!(
        tuned_log.first().map(|l| l.0),
        Some(1),
        "a new run counts from step 1"
    );
    let early = |log: &[(u64, f32)]| mean(&log[..10]);
    assert!(
        early(&tuned_log) < LEARNED_RATIO * early(&base_log),
        "fine-tuned start {} vs fresh start {}",
        early(&tuned_log),
        early(&base_log)
    );
    // The captions keep their token ids: the tokenizer is the checkpoint's, not a new one.
    assert_eq!(
        std::fs::read(best.join("tokenizer.json")).unwrap(),
        std::fs::read(tuned.join("best/tokenizer.json")).unwrap()
    );

    // The subject rule may be switched on when fine-tuning: same vocabulary, the rule added,
    // and the new checkpoint loads (config.toml and tokenizer.json agree).
    let with_rule = tmp.path().join("with_rule.toml");
    let text = std::fs::read_to_string(SMOKE).unwrap();
    assert!(text.contains("[text]\n"), "smoke config has a [text] table");
    std::fs::write(
        &with_rule,
        text.replace("[text]\n", "[text]\ncanonical_subjects = true\n"),
    )
    .unwrap();
    let ruled = tmp.path().join("ruled");
    let init = ["--init-from", best.to_str().unwrap()];
    ok(&train(&ruled, with_rule.to_str().unwrap(), &init));
    let json = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("tokenizer.json")).unwrap()).unwrap()
    };
    let (before, after) = (json(&best), json(&ruled.join("best")));
    assert_eq!(before["model"], after["model"], "the vocabulary is kept");
    assert!(
        after["normalizer"].to_string().contains("somebody"),
        "{}",
        after["normalizer"]
    );
    let loaded =
        semboost_diffusion::LoadedModel::load(&ruled.join("best"), &semboost_model::test_device())
            .expect("the fine-tuned checkpoint loads");
    assert!(loaded.tokenizer.canonicalizes_subjects());
    // ... and not off again.
    let out = train(
        &tmp.path().join("unruled"),
        SMOKE,
        &["--init-from", ruled.join("best").to_str().unwrap()],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("canonical_subjects"));

    // Another architecture is refused before any step; --init-from and --resume exclude each other.
    let wider = tmp.path().join("wider.toml");
    let text = std::fs::read_to_string(SMOKE).unwrap();
    std::fs::write(&wider, text.replace("latent_dim = 32", "latent_dim = 48")).unwrap();
    let refused = tmp.path().join("refused");
    let out = train(
        &refused,
        wider.to_str().unwrap(),
        &["--init-from", best.to_str().unwrap()],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--init-from") && err.contains("[model]"),
        "{err}"
    );
    assert!(
        !refused.join("checkpoints").exists(),
        "a refused run trained"
    );
    let out = train(
        &refused,
        SMOKE,
        &["--init-from", best.to_str().unwrap(), "--resume"],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
}
