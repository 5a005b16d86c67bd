//! The model built into the binary (issue #17): `semboost --version` names it, `generate` runs
//! from it with no path into the source tree, `SEMBOOST_MODEL_DIR` and `--checkpoint` override it.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");

/// `semboost generate` (few steps, short) from `cwd` with the cache in `cache` and
/// `SEMBOOST_MODEL_DIR` set to `model_dir` (or removed).
fn generate(cwd: &Path, cache: &Path, model_dir: Option<&str>, extra: &[&str]) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.current_dir(cwd)
        .env("XDG_CACHE_HOME", cache)
        .args([
            "generate",
            "--steps",
            "3",
            "--length",
            "20",
            "--text",
            "a person walks",
        ])
        .args(extra);
    match model_dir {
        Some(dir) => cmd.env("SEMBOOST_MODEL_DIR", dir),
        None => cmd.env_remove("SEMBOOST_MODEL_DIR"),
    };
    cmd.output().expect("run semboost")
}

fn text(out: &Output) -> String {
    format!(
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn version_names_the_built_in_model() {
    let out = Command::new(BIN).arg("--version").output().unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let (latent_dim, step) = embedded_model_size_and_step();
    let expected = format!("model: demo (camd, D {latent_dim}, 263 features, step {step}");
    assert!(stdout.contains(&expected), "{stdout}\nexpected: {expected}");
}

/// `[model] latent_dim` and `meta.json`'s step of the files the binary embeds (models/demo).
fn embedded_model_size_and_step() -> (i64, u64) {
    let read = |file: &str| std::fs::read_to_string(Path::new(DEMO).join(file)).unwrap();
    let config: toml::Table = read("config.toml").parse().unwrap();
    let meta: serde_json::Value = serde_json::from_str(&read("meta.json")).unwrap();
    (
        config["model"]["latent_dim"].as_integer().unwrap(),
        meta["step"].as_u64().unwrap(),
    )
}

#[test]
fn generates_from_the_built_in_model_in_any_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let out = generate(tmp.path(), &cache, None, &["--out", "w.bvh"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(tmp.path().join("w.bvh").is_file());
    // Unpacked once under the cache, named by content; a second run reuses it.
    let unpacked: Vec<_> = std::fs::read_dir(cache.join("semboost")).unwrap().collect();
    assert_eq!(unpacked.len(), 1);
    let out = generate(tmp.path(), &cache, Some(""), &["--out", "w2.npy"]);
    assert!(
        out.status.success(),
        "an empty SEMBOOST_MODEL_DIR is unset: {}",
        text(&out)
    );
}

#[test]
fn the_environment_and_the_flag_override_the_built_in_model() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let missing = tmp.path().join("no-such-model");
    let out = generate(tmp.path(), &cache, missing.to_str(), &["--out", "w.npy"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("no-such-model"), "{}", text(&out));
    assert!(
        !cache.exists(),
        "the built-in model is not unpacked when overridden"
    );
    let out = generate(
        tmp.path(),
        &cache,
        missing.to_str(),
        &["--checkpoint", DEMO, "--out", "w.npy"],
    );
    assert!(out.status.success(), "--checkpoint wins: {}", text(&out));
}
