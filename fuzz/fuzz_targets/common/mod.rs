//! Helpers shared by the targets whose readers take a path: the input is written to one file per
//! fuzzing process (in `$TMPDIR`, a tmpfs on most machines) and read back from there.

#![allow(dead_code)]

use std::path::PathBuf;

/// Writes `data` to this process's scratch file with extension `ext` and returns its path.
pub fn scratch_file(data: &[u8], ext: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!(
        "semboost-fuzz-{}-{}.{ext}",
        std::process::id(),
        env!("CARGO_BIN_NAME")
    ));
    std::fs::write(&path, data).expect("the fuzzer's scratch file must be writable");
    path
}
