//! Which checkpoints a run directory keeps: the newest `keep_last` step directories
//! (`checkpoints/step-00001234`) and `best/` (lowest mean loss since the previous checkpoint).

use std::path::{Path, PathBuf};

use crate::error::{DiffusionError, Result};

/// Sub-directory of the run directory holding the step checkpoints.
pub const CHECKPOINTS_DIR: &str = "checkpoints";
/// Sub-directory of the run directory holding the best checkpoint.
pub const BEST_DIR: &str = "best";
/// Prefix of a step checkpoint's directory name.
pub const STEP_PREFIX: &str = "step-";

/// The directory of the checkpoint after `step` steps.
pub fn step_dir(run_dir: &Path, step: u64) -> PathBuf {
    run_dir
        .join(CHECKPOINTS_DIR)
        .join(format!("{STEP_PREFIX}{step:08}"))
}

/// Step checkpoints of `run_dir`, oldest first (hidden temporary directories are ignored).
pub fn step_checkpoints(run_dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let root = run_dir.join(CHECKPOINTS_DIR);
    if !root.is_dir() {
        return Ok(Vec::new());
    }
    let entries = std::fs::read_dir(&root).map_err(|e| DiffusionError::Checkpoint {
        path: root.clone(),
        message: e.to_string(),
    })?;
    let mut found: Vec<(u64, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name.strip_prefix(STEP_PREFIX)?.parse().ok()?;
            e.path().is_dir().then(|| (step, e.path()))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// The newest step checkpoint, if any.
pub fn newest_checkpoint(run_dir: &Path) -> Result<Option<(u64, PathBuf)>> {
    Ok(step_checkpoints(run_dir)?.pop())
}

/// Removes the temporaries a killed run left in `run_dir` and its `checkpoints/` (a
/// `.step-00000500.tmp-PID/` whose process is gone, a `.best.old-PID/`), which nothing else
/// would ever remove. Returns their names.
pub fn remove_stale_temporaries(run_dir: &Path) -> Result<Vec<String>> {
    let mut removed = Vec::new();
    for dir in [run_dir.to_path_buf(), run_dir.join(CHECKPOINTS_DIR)] {
        let names = semboost_motion::io::temp::remove_stale_in(&dir).map_err(|e| {
            DiffusionError::Checkpoint {
                path: dir.clone(),
                message: format!("cannot remove a stale temporary: {e}"),
            }
        })?;
        removed.extend(names);
    }
    Ok(removed)
}

/// Deletes all but the newest `keep_last` step checkpoints.
pub fn prune(run_dir: &Path, keep_last: usize) -> Result<()> {
    let all = step_checkpoints(run_dir)?;
    let excess = all.len().saturating_sub(keep_last.max(1));
    for (_, dir) in &all[..excess] {
        std::fs::remove_dir_all(dir).map_err(|e| DiffusionError::Checkpoint {
            path: dir.clone(),
            message: e.to_string(),
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_killed_runs_temporaries_are_removed() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(step_dir(tmp.path(), 5)).unwrap();
        // No process has this pid (Linux caps pids at 2^22).
        let dead = format!(".step-00000010.tmp-{}", u32::MAX - 1);
        std::fs::create_dir_all(tmp.path().join(CHECKPOINTS_DIR).join(&dead)).unwrap();
        let old_best = format!(".best.old-{}", u32::MAX - 1);
        std::fs::create_dir_all(tmp.path().join(&old_best)).unwrap();
        let removed = remove_stale_temporaries(tmp.path()).unwrap();
        if cfg!(target_os = "linux") {
            assert_eq!(removed.len(), 2, "{removed:?}");
            assert!(!tmp.path().join(CHECKPOINTS_DIR).join(&dead).exists());
        }
        assert!(step_dir(tmp.path(), 5).is_dir(), "a real checkpoint stays");
    }

    #[test]
    fn keeps_the_newest() {
        let tmp = tempfile::tempdir().unwrap();
        for step in [5, 10, 15, 20] {
            std::fs::create_dir_all(step_dir(tmp.path(), step)).unwrap();
        }
        std::fs::create_dir_all(
            tmp.path()
                .join(CHECKPOINTS_DIR)
                .join(".step-00000025.tmp-1"),
        )
        .unwrap();
        prune(tmp.path(), 2).unwrap();
        let left: Vec<u64> = step_checkpoints(tmp.path())
            .unwrap()
            .into_iter()
            .map(|(s, _)| s)
            .collect();
        assert_eq!(left, [15, 20]);
        assert_eq!(newest_checkpoint(tmp.path()).unwrap().unwrap().0, 20);
    }
}
