//! A fixture folder shared by the tests of one test binary.
//!
//! Fixtures held in a `static` outlive `main`, so a `tempfile::TempDir` there is never dropped:
//! each run left its synthesized dataset (~170 MB) in /tmp. Cargo's per-target scratch folder
//! (`CARGO_TARGET_TMPDIR`) is reused instead, emptied when a run first asks for it.

use std::path::{Path, PathBuf};

/// `CARGO_TARGET_TMPDIR/<name>`, emptied and created.
pub fn fresh_scratch_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("empty the scratch folder");
    }
    std::fs::create_dir_all(&dir).expect("create the scratch folder");
    dir
}
