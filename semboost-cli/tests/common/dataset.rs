//! A small enhanced dataset made with the CLI's own `synth` and `enhance`, for the tests that
//! train on a `[data] dir`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// `root/raw` (`semboost synth --clips CLIPS --seed SEED`) and its Semantic Enhancement
/// `root/enhanced`, which is returned.
pub fn enhanced_dataset(bin: &str, root: &Path, clips: usize, seed: u64) -> PathBuf {
    let raw = root.join("raw");
    let enhanced = root.join("enhanced");
    let run = |args: &[&str]| {
        let out = Command::new(bin).args(args).output().expect("run semboost");
        assert!(
            out.status.success(),
            "semboost {args:?} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let (clips, seed) = (clips.to_string(), seed.to_string());
    let raw_arg = raw.to_str().unwrap();
    run(&[
        "synth", "--out", raw_arg, "--clips", &clips, "--seed", &seed,
    ]);
    run(&[
        "enhance",
        "--dataset",
        raw_arg,
        "--out",
        enhanced.to_str().unwrap(),
    ]);
    enhanced
}
