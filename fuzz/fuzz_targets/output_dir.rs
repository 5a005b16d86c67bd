//! Directory outputs (`semboost_motion::io::write_dir`, issue #39): whatever a directory's
//! manifest says and whatever it holds, an output either replaces it with exactly the new
//! files or is refused and leaves it byte for byte; a file the manifest does not list is never
//! removed, and no temporary is left beside it.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use semboost_motion::io::{check_output_dir, write_dir, OutputError, MANIFEST_FILE};

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(here) = pending.pop() {
        for entry in std::fs::read_dir(&here).unwrap() {
            let entry = entry.unwrap();
            let path = entry.path();
            if entry.file_type().unwrap().is_dir() {
                pending.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&path).unwrap_or_default()));
            }
        }
    }
    out.sort();
    out
}

fuzz_target!(|data: &[u8]| {
    // First byte: which files the existing directory holds; the rest: its manifest.
    let Some((&mask, manifest)) = data.split_first() else {
        return;
    };
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("out");
    std::fs::create_dir(&dir).unwrap();
    let names = ["config.toml", "ema.bpk", "notes.txt", "sub/a.npy"];
    for (k, name) in names.iter().enumerate() {
        if mask & (1 << k) != 0 {
            let path = dir.join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, name.as_bytes()).unwrap();
        }
    }
    if mask & 0x80 != 0 {
        std::fs::write(dir.join(MANIFEST_FILE), manifest).unwrap();
    }
    let before = listing(&dir);
    let written = ["config.toml", "ema.bpk"];
    let checked = check_output_dir(&dir, &written);
    let result = write_dir(&dir, |tmp| -> Result<(), OutputError> {
        for name in written {
            std::fs::write(tmp.join(name), b"new").map_err(|e| OutputError::io(tmp, e))?;
        }
        Ok(())
    });
    assert_eq!(checked.is_ok(), result.is_ok(), "the check and the write agree");
    match result {
        Ok(()) => {
            let after: Vec<String> = listing(&dir).into_iter().map(|(n, _)| n).collect();
            let mut expected = vec!["config.toml", "ema.bpk", MANIFEST_FILE];
            expected.sort();
            assert_eq!(after, expected);
            let listed = String::from_utf8_lossy(manifest);
            for (name, _) in &before {
                let ours = written.contains(&name.as_str())
                    || name == MANIFEST_FILE
                    || (mask & 0x80 != 0 && listed.lines().any(|l| l == name));
                assert!(ours, "{name} was removed though semboost never wrote it");
            }
        }
        Err(_) => assert_eq!(listing(&dir), before, "a refused output changes nothing"),
    }
    let beside: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
    assert_eq!(beside.len(), 1, "no temporary beside the output");
});
