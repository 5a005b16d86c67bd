//! The shipped model (issue #17; feature `shipped-model`, on by default): `models/demo` (9 MB)
//! is embedded with `include_bytes!`, so `cargo install --path semboost-cli` gives a binary that
//! generates wherever it is installed, and a program that depends on this crate gets the same
//! model with [`LoadedModel::shipped`] — the same bytes the binary embeds.
//!
//! Checkpoints are directories read by [`LoadedModel::load`] (docs/design.md §Checkpoints), so the
//! embedded files are unpacked once into the user's cache (`$XDG_CACHE_HOME/semboost`, else
//! `~/.cache/semboost`, else the system temp directory), in a directory named after a hash of
//! their contents: a binary with a retrained model never reuses an older copy, and a damaged copy
//! is noticed (every byte is compared) and rewritten. The directory is written under a temporary
//! name and renamed into place, so concurrent first runs cannot see half a model.
//!
//! Order of precedence: `--checkpoint DIR`, then `SEMBOOST_MODEL_DIR`, then the embedded model.

use std::path::{Path, PathBuf};

use burn::tensor::Device;

use super::LoadedModel;
use crate::checkpoint::ckpt_err;
use crate::error::Result;

/// Environment variable naming a checkpoint directory to use instead of the embedded model.
pub const MODEL_DIR_ENV: &str = "SEMBOOST_MODEL_DIR";

/// The shipped model in one line (architecture, width, features, training step and revision,
/// content hash), for `semboost --version`.
pub const SHIPPED_MODEL: &str = env!("SEMBOOST_SHIPPED_MODEL");

/// Content hash of the embedded files (computed by `build.rs`).
const HASH: &str = env!("SEMBOOST_SHIPPED_MODEL_HASH");

/// The checkpoint files, as `build.rs` hashes them.
pub const SHIPPED_MODEL_FILES: [(&str, &[u8]); 6] = [
    (
        "config.toml",
        include_bytes!("../../../models/demo/config.toml"),
    ),
    ("ema.bpk", include_bytes!("../../../models/demo/ema.bpk")),
    ("mean.npy", include_bytes!("../../../models/demo/mean.npy")),
    ("std.npy", include_bytes!("../../../models/demo/std.npy")),
    (
        "meta.json",
        include_bytes!("../../../models/demo/meta.json"),
    ),
    (
        "tokenizer.json",
        include_bytes!("../../../models/demo/tokenizer.json"),
    ),
];

impl LoadedModel {
    /// The shipped model on `device` (unpacked into the user's cache once, then loaded as any
    /// checkpoint directory).
    pub fn shipped(device: &Device) -> Result<Self> {
        Self::load(&unpacked(&cache_root())?, device)
    }
}

/// The checkpoint directory to use when none is named: `$SEMBOOST_MODEL_DIR` if set and
/// non-empty, else the embedded model unpacked into the cache.
pub fn default_checkpoint() -> Result<PathBuf> {
    match std::env::var_os(MODEL_DIR_ENV) {
        Some(dir) if !dir.is_empty() => Ok(PathBuf::from(dir)),
        _ => unpacked(&cache_root()),
    }
}

/// `--checkpoint DIR` when given, else [`default_checkpoint`].
pub fn checkpoint_or_default(checkpoint: Option<&Path>) -> Result<PathBuf> {
    match checkpoint {
        Some(dir) => Ok(dir.to_path_buf()),
        None => default_checkpoint(),
    }
}

/// `$XDG_CACHE_HOME/semboost`, else `$HOME/.cache/semboost`, else `<temp>/semboost`.
fn cache_root() -> PathBuf {
    let absolute = |v: Option<std::ffi::OsString>| v.map(PathBuf::from).filter(|p| p.is_absolute());
    absolute(std::env::var_os("XDG_CACHE_HOME"))
        .or_else(|| absolute(std::env::var_os("HOME")).map(|h| h.join(".cache")))
        .unwrap_or_else(std::env::temp_dir)
        .join("semboost")
}

/// The embedded model unpacked under `root` (written first if missing or different).
fn unpacked(root: &Path) -> Result<PathBuf> {
    let dir = root.join(format!("model-demo-{HASH}"));
    if is_complete(&dir) {
        return Ok(dir);
    }
    std::fs::create_dir_all(root).map_err(|e| {
        ckpt_err(
            root,
            format!("cannot create it to unpack the built-in model: {e}"),
        )
    })?;
    let tmp = root.join(format!(".model-demo-{HASH}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).map_err(|e| ckpt_err(&tmp, format!("cannot create it: {e}")))?;
    for (name, bytes) in SHIPPED_MODEL_FILES {
        let path = tmp.join(name);
        std::fs::write(&path, bytes)
            .map_err(|e| ckpt_err(&path, format!("cannot write it: {e}")))?;
    }
    // A damaged copy in the way is replaced; a complete one made meanwhile by another process
    // wins the rename race and is used as is.
    if dir.exists() && !is_complete(&dir) {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let renamed = std::fs::rename(&tmp, &dir);
    let _ = std::fs::remove_dir_all(&tmp);
    if is_complete(&dir) {
        Ok(dir)
    } else {
        renamed.map_err(|e| ckpt_err(&dir, format!("cannot move the built-in model here: {e}")))?;
        Err(ckpt_err(
            &dir,
            "the unpacked built-in model does not match the binary's",
        ))
    }
}

/// Every embedded file is present in `dir` with the same bytes.
fn is_complete(dir: &Path) -> bool {
    SHIPPED_MODEL_FILES
        .iter()
        .all(|(name, bytes)| std::fs::read(dir.join(name)).is_ok_and(|b| b == *bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unpacks_once_and_repairs_a_damaged_copy() {
        let root = tempfile::tempdir().unwrap();
        let dir = unpacked(root.path()).unwrap();
        assert!(is_complete(&dir));
        std::fs::write(dir.join("ema.bpk"), b"truncated").unwrap();
        assert_eq!(unpacked(root.path()).unwrap(), dir);
        assert!(is_complete(&dir));
        // No temporary directory is left behind.
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }

    #[test]
    fn the_description_names_the_model() {
        assert!(SHIPPED_MODEL.starts_with("demo (camd"), "{SHIPPED_MODEL}");
    }
}
