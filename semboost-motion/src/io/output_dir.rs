//! Directory outputs — checkpoints, imported models, evaluators (issue #39): the directory
//! appears whole or not at all, and an existing directory is replaced only when it holds exactly
//! what semboost wrote there.
//!
//! [`write_dir`] fills a hidden sibling (`.NAME.tmp-PID`), lists its files in a manifest
//! ([`MANIFEST_FILE`]) and renames it over the target. A directory already at the target is
//! replaced only when every file in it is in its own manifest — or, for a directory written
//! before manifests existed, among the files about to be written; anything else (a user's notes
//! inside a checkpoint, a folder that merely holds a `config.toml`) is refused with the extra
//! files named, and a regular file at the target is refused, never moved aside.
//! [`check_output_dir`] applies the same rule before any work starts.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::output_error::OutputError;
use super::temp;

/// The manifest of a directory semboost wrote: one relative path per line, `/`-separated.
pub const MANIFEST_FILE: &str = ".semboost-files";

/// Most entries listed when a directory is inspected; beyond it the directory is not ours.
const MAX_LISTED_ENTRIES: usize = 100_000;

/// Foreign files named in an error.
const NAMED_FOREIGN_FILES: usize = 5;

/// Checks before work that `dir` may receive a directory output: absent, or a directory holding
/// only files of its manifest or named in `written` (the top-level files the writer writes).
pub fn check_output_dir(dir: &Path, written: &[&str]) -> Result<(), OutputError> {
    let written: BTreeSet<String> = written.iter().map(|s| s.to_string()).collect();
    check_replaceable(dir, &written)
}

/// Checks before work that a dataset may be written into `dir`: absent, or an empty directory
/// (`synth`, `enhance --dataset`; a dataset's files are too many to stage and rename).
pub fn check_new_dataset_dir(dir: &Path) -> Result<(), OutputError> {
    let Ok(meta) = std::fs::metadata(dir) else {
        return Ok(());
    };
    if !meta.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()));
    }
    let entries = std::fs::read_dir(dir).map_err(|e| OutputError::io(dir, e))?;
    let mut names: Vec<String> = entries
        .take(NAMED_FOREIGN_FILES + 1)
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    names.sort();
    if names.len() > NAMED_FOREIGN_FILES {
        names.truncate(NAMED_FOREIGN_FILES);
        names.push("…".into());
    }
    Err(OutputError::NotEmpty {
        dir: dir.to_path_buf(),
        listed: names.join(", "),
    })
}

/// Writes the directory `dir` whole: `fill` writes its files into a hidden sibling, which is
/// renamed over `dir` when it succeeds and removed when it fails. An existing `dir` must obey
/// the rule of the module docs. The parent folders are created.
pub fn write_dir<E: From<OutputError>>(
    dir: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let name = dir
        .file_name()
        .ok_or_else(|| OutputError::io(dir, "not a directory name"))?
        .to_string_lossy()
        .into_owned();
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if dir.exists() && !dir.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()).into());
    }
    std::fs::create_dir_all(parent).map_err(|e| OutputError::io(parent, e))?;
    let pid = std::process::id();
    let staging = parent.join(format!(".{name}.tmp-{pid}"));
    let _staging_guard = temp::track(&staging);
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| OutputError::io(&staging, e))?;
    }
    std::fs::create_dir(&staging).map_err(|e| OutputError::io(&staging, e))?;
    let result = fill(&staging).and_then(|()| Ok(install(dir, parent, &name, &staging)?));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result
}

/// Writes the staging directory's manifest and renames it over `dir` (after the rule's check).
fn install(dir: &Path, parent: &Path, name: &str, staging: &Path) -> Result<(), OutputError> {
    let files = list_files(staging)?;
    let mut manifest: String = files.iter().map(|f| format!("{f}\n")).collect();
    if manifest.is_empty() {
        manifest.push('\n');
    }
    std::fs::write(staging.join(MANIFEST_FILE), manifest)
        .map_err(|e| OutputError::io(staging, e))?;
    if !dir.exists() {
        return std::fs::rename(staging, dir).map_err(|e| OutputError::io(dir, e));
    }
    check_replaceable(dir, &files)?;
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    let _old_guard = temp::track(&old);
    std::fs::rename(dir, &old).map_err(|e| OutputError::io(dir, e))?;
    if let Err(e) = std::fs::rename(staging, dir) {
        // Put the old directory back rather than leave the user with neither.
        let _ = std::fs::rename(&old, dir);
        return Err(OutputError::io(dir, e));
    }
    std::fs::remove_dir_all(&old).map_err(|e| OutputError::io(&old, e))
}

/// `Ok` when `dir` is absent or holds only files of its manifest or of `written`.
fn check_replaceable(dir: &Path, written: &BTreeSet<String>) -> Result<(), OutputError> {
    let Ok(meta) = std::fs::metadata(dir) else {
        return Ok(());
    };
    if !meta.is_dir() {
        return Err(OutputError::NotADirectory(dir.to_path_buf()));
    }
    let ours = read_manifest(dir);
    let foreign: Vec<String> = list_files(dir)?
        .into_iter()
        .filter(|f| f != MANIFEST_FILE && !ours.contains(f) && !written.contains(f))
        .collect();
    if foreign.is_empty() {
        return Ok(());
    }
    let mut listed: Vec<&str> = foreign
        .iter()
        .take(NAMED_FOREIGN_FILES)
        .map(String::as_str)
        .collect();
    if foreign.len() > NAMED_FOREIGN_FILES {
        listed.push("…");
    }
    Err(OutputError::ForeignFiles {
        dir: dir.to_path_buf(),
        count: foreign.len(),
        listed: listed.join(", "),
        manifest: MANIFEST_FILE,
    })
}

/// The manifest's entries (empty when there is none or it cannot be read).
fn read_manifest(dir: &Path) -> BTreeSet<String> {
    std::fs::read_to_string(dir.join(MANIFEST_FILE))
        .map(|text| {
            text.lines()
                .filter(|l| !l.is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

/// Every file under `dir`, relative and `/`-separated, sorted; symlinks are entries, not
/// followed; an empty subfolder is listed as `name/`. More than [`MAX_LISTED_ENTRIES`] entries
/// list the first ones and a marker that never matches a manifest.
fn list_files(dir: &Path) -> Result<BTreeSet<String>, OutputError> {
    let mut out = BTreeSet::new();
    let mut pending = vec![PathBuf::new()];
    while let Some(rel) = pending.pop() {
        let here = dir.join(&rel);
        let entries = std::fs::read_dir(&here).map_err(|e| OutputError::io(&here, e))?;
        let mut empty = true;
        for entry in entries {
            empty = false;
            let entry = entry.map_err(|e| OutputError::io(&here, e))?;
            let child = rel.join(entry.file_name());
            let kind = entry.file_type().map_err(|e| OutputError::io(&here, e))?;
            if kind.is_dir() {
                pending.push(child);
            } else {
                out.insert(slash_path(&child));
            }
            if out.len() + pending.len() > MAX_LISTED_ENTRIES {
                out.insert(format!("(more than {MAX_LISTED_ENTRIES} entries)"));
                return Ok(out);
            }
        }
        if empty && !rel.as_os_str().is_empty() {
            out.insert(format!("{}/", slash_path(&rel)));
        }
    }
    Ok(out)
}

fn slash_path(rel: &Path) -> String {
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fill(files: &'static [&'static str]) -> impl FnOnce(&Path) -> Result<(), OutputError> {
        move |dir| {
            for f in files {
                let path = dir.join(f);
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(path, f).map_err(|e| OutputError::io(dir, e))?;
            }
            Ok(())
        }
    }

    fn names(dir: &Path) -> BTreeSet<String> {
        list_files(dir).unwrap()
    }

    #[test]
    fn a_new_directory_gets_its_files_and_a_manifest() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("ckpt");
        write_dir(&dir, fill(&["config.toml", "sub/ema.bpk"])).unwrap();
        let got = names(&dir);
        assert!(
            got.contains("config.toml") && got.contains("sub/ema.bpk"),
            "{got:?}"
        );
        assert_eq!(
            read_manifest(&dir),
            ["config.toml", "sub/ema.bpk"].map(String::from).into()
        );
        assert_eq!(
            std::fs::read_dir(root.path()).unwrap().count(),
            1,
            "no temporaries"
        );
    }

    #[test]
    fn our_own_directory_is_replaced_and_a_users_file_is_refused() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("ckpt");
        write_dir(&dir, fill(&["config.toml", "ema.bpk"])).unwrap();
        write_dir(&dir, fill(&["config.toml"])).unwrap();
        assert!(!dir.join("ema.bpk").exists(), "replaced whole");
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let err = write_dir(&dir, fill(&["config.toml"])).unwrap_err();
        assert!(
            matches!(err, OutputError::ForeignFiles { count: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("notes.txt"), "{err}");
        assert_eq!(
            std::fs::read_to_string(dir.join("notes.txt")).unwrap(),
            "mine"
        );
        crate::assert_err!(
            check_output_dir(&dir, &["config.toml"]),
            Err(OutputError::ForeignFiles { .. })
        );
        assert_eq!(
            std::fs::read_dir(root.path()).unwrap().count(),
            1,
            "no temporaries"
        );
    }

    #[test]
    fn a_folder_that_merely_holds_a_config_is_not_replaced() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("project");
        std::fs::create_dir_all(dir.join("src")).unwrap();
        std::fs::write(dir.join("config.toml"), "x").unwrap();
        std::fs::write(dir.join("src/main.rs"), "fn main() {}").unwrap();
        let err = write_dir(&dir, fill(&["config.toml", "ema.bpk"])).unwrap_err();
        assert!(err.to_string().contains("src/main.rs"), "{err}");
        assert!(dir.join("src/main.rs").exists());
    }

    #[test]
    fn an_older_directory_without_a_manifest_is_replaced_when_it_holds_only_our_files() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("best");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("ema.bpk"), "old").unwrap();
        check_output_dir(&dir, &["ema.bpk", "config.toml"]).unwrap();
        write_dir(&dir, fill(&["ema.bpk", "config.toml"])).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("ema.bpk")).unwrap(),
            "ema.bpk"
        );
    }

    #[test]
    fn a_file_is_refused_not_moved() {
        let root = tempfile::tempdir().unwrap();
        let file = root.path().join("evaluator");
        std::fs::write(&file, "mine").unwrap();
        crate::assert_err!(
            check_output_dir(&file, &[]),
            Err(OutputError::NotADirectory(_))
        );
        let err = write_dir(&file, fill(&["a"])).unwrap_err();
        assert!(matches!(err, OutputError::NotADirectory(_)), "{err}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
        assert_eq!(
            std::fs::read_dir(root.path()).unwrap().count(),
            1,
            "nothing hidden beside it"
        );
    }

    #[test]
    fn a_dataset_goes_into_a_new_or_empty_directory_only() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("ds");
        check_new_dataset_dir(&dir).unwrap();
        std::fs::create_dir(&dir).unwrap();
        check_new_dataset_dir(&dir).unwrap();
        std::fs::write(dir.join("000000.npy"), "mine").unwrap();
        let err = check_new_dataset_dir(&dir).unwrap_err();
        assert!(err.to_string().contains("000000.npy"), "{err}");
        crate::assert_err!(
            check_new_dataset_dir(&dir.join("000000.npy")),
            Err(OutputError::NotADirectory(_))
        );
    }

    #[test]
    fn a_failed_fill_leaves_the_old_directory() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("ckpt");
        write_dir(&dir, fill(&["config.toml"])).unwrap();
        let result: Result<(), OutputError> =
            write_dir(&dir, |_| Err(OutputError::io(Path::new("x"), "boom")));
        assert!(result.is_err());
        assert_eq!(
            std::fs::read_to_string(dir.join("config.toml")).unwrap(),
            "config.toml"
        );
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }
}
