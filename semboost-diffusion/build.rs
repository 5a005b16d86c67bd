//! Describes the model that `src/pipeline/shipped.rs` embeds (`../models/demo`, feature
//! `shipped-model`) for `semboost --version` and for the name of the directory it is unpacked to: its step, git
//! revision and architecture (read from `meta.json` / `config.toml`) and an FNV-1a hash of its
//! files, so a binary built with a retrained model never reuses an older unpacked copy.
//!
//! Plain string scanning keeps the script free of build dependencies (it runs on every clean
//! build of the CLI).

use std::path::Path;

/// The files of the shipped checkpoint, in the order `src/pipeline/shipped.rs` embeds them.
const FILES: [&str; 6] = [
    "config.toml",
    "ema.bpk",
    "mean.npy",
    "std.npy",
    "meta.json",
    "tokenizer.json",
];

fn main() {
    println!("cargo:rerun-if-env-changed=CARGO_FEATURE_SHIPPED_MODEL");
    if std::env::var_os("CARGO_FEATURE_SHIPPED_MODEL").is_none() {
        return;
    }
    // Read at run time, not with `env!`: a build script compiled in one checkout is reused by
    // a clone elsewhere that shares the target directory, and `env!` would point it back at
    // the first checkout (seen when CI's clone and a working tree shared one target dir).
    let manifest_dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = Path::new(&manifest_dir).join("../models/demo");
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for name in FILES {
        let path = dir.join(name);
        println!("cargo:rerun-if-changed={}", path.display());
        let bytes = std::fs::read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e} (the shipped model must be present to build with the `shipped-model` feature)",
                path.display()
            )
        });
        for b in name.bytes().chain(bytes) {
            hash ^= b as u64;
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    let meta = std::fs::read_to_string(dir.join("meta.json")).unwrap_or_default();
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    let step = json_value(&meta, "step").unwrap_or_else(|| "?".into());
    let revision = json_value(&meta, "git_revision").unwrap_or_else(|| "?".into());
    let revision: String = revision.chars().take(10).collect();
    let arch = toml_value(&config, "arch").unwrap_or_else(|| "?".into());
    let width = toml_value(&config, "latent_dim").unwrap_or_else(|| "?".into());
    let features = toml_value(&config, "features").unwrap_or_else(|| "?".into());
    let description = format!(
        "demo ({arch}, D {width}, {features} features, step {step}, trained at {revision}, content {hash:016x})"
    );
    println!("cargo:rustc-env=SEMBOOST_SHIPPED_MODEL={description}");
    println!("cargo:rustc-env=SEMBOOST_SHIPPED_MODEL_HASH={hash:016x}");
}

/// The scalar after `"key":` in a flat JSON object, without quotes.
fn json_value(text: &str, key: &str) -> Option<String> {
    let rest = &text[text.find(&format!("\"{key}\""))? + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    let end = rest.find([',', '}', '\n']).unwrap_or(rest.len());
    Some(rest[..end].trim().trim_matches('"').to_string())
}

/// The value of the first `key = value` line of a TOML file, without quotes.
fn toml_value(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|line| {
        let (k, v) = line.split_once('=')?;
        (k.trim() == key).then(|| v.trim().trim_matches('"').to_string())
    })
}
