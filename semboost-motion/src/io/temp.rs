//! The temporaries a process has open (issue #39): every hidden staging file or directory the
//! writers here create ([`super::atomic_write`], [`super::OutputGroup`], [`super::output_dir`],
//! the dataset writers) is listed while it exists, so that a Ctrl-C or `kill` handler can remove
//! them all ([`remove_all`]) before the process exits, instead of leaving `.partial-` and `.tmp-`
//! files behind that no later run cleans up.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A listed temporary: listed on creation, unlisted when dropped (after its rename or removal).
#[derive(Debug)]
pub struct TempGuard {
    path: PathBuf,
}

/// Lists `path` as a temporary until the returned guard is dropped.
pub fn track(path: &Path) -> TempGuard {
    if let Ok(mut live) = LIVE.lock() {
        live.push(path.to_path_buf());
    }
    TempGuard {
        path: path.to_path_buf(),
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Ok(mut live) = LIVE.lock() {
            if let Some(k) = live.iter().rposition(|p| *p == self.path) {
                live.swap_remove(k);
            }
        }
    }
}

/// Removes every listed temporary that still exists (files and directories); for signal
/// handlers, right before the process exits. Returns how many were removed.
pub fn remove_all() -> usize {
    // A handler may run while a writer holds the lock for a moment: wait for it, never panic.
    let live = match LIVE.lock() {
        Ok(mut live) => std::mem::take(&mut *live),
        Err(poisoned) => std::mem::take(&mut *poisoned.into_inner()),
    };
    remove_paths(&live)
}

/// Removes each path that exists (a directory with its contents); returns how many were removed.
fn remove_paths(paths: &[PathBuf]) -> usize {
    paths
        .iter()
        .filter(|path| {
            let removed = match std::fs::symlink_metadata(path) {
                Ok(meta) if meta.is_dir() => std::fs::remove_dir_all(path),
                Ok(_) => std::fs::remove_file(path),
                Err(_) => return false,
            };
            removed.is_ok()
        })
        .count()
}

/// Whether `path` is listed.
pub fn is_listed(path: &Path) -> bool {
    LIVE.lock().is_ok_and(|live| live.iter().any(|p| p == path))
}

/// Whether `name` is one of the hidden temporaries semboost's writers make: `.NAME.tmp-PID…`,
/// `.NAME.partial-PID-K…` or `.NAME.old-PID`, and the PID it carries.
pub fn temp_owner(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    ["tmp-", "partial-", "old-"].iter().find_map(|marker| {
        let (_, after) = rest.rsplit_once(&format!(".{marker}"))?;
        let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
        digits.parse().ok()
    })
}

/// Whether the process `pid` is alive (Linux: `/proc/PID`; elsewhere only our own pid counts).
pub fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    cfg!(target_os = "linux") && Path::new(&format!("/proc/{pid}")).exists()
}

/// Removes the temporaries in `dir` (not below) that a process no longer running left behind:
/// a killed run's `.step-00000500.tmp-PID/`, a `.ema.bpk.tmp-PID`. Returns the names removed.
pub fn remove_stale_in(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(removed);
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temp_owner(&name) else {
            continue;
        };
        if process_alive(pid) {
            continue;
        }
        let path = entry.path();
        if entry.file_type()?.is_dir() {
            std::fs::remove_dir_all(&path)?;
        } else {
            std::fs::remove_file(&path)?;
        }
        removed.push(name);
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_carry_their_owner() {
        assert_eq!(temp_owner(".step-00000500.tmp-4242"), Some(4242));
        assert_eq!(temp_owner(".t.partial-77-3.npy"), Some(77));
        assert_eq!(temp_owner(".best.old-9"), Some(9));
        assert_eq!(temp_owner("step-00000500"), None);
        assert_eq!(temp_owner(".hidden"), None);
        assert_eq!(temp_owner(".x.tmp-abc"), None);
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        // No process has pid u32::MAX - 1 (Linux caps pids at 2^22).
        let dead = format!(".step-00000500.tmp-{}", u32::MAX - 1);
        std::fs::create_dir(dir.path().join(&dead)).unwrap();
        std::fs::write(dir.path().join(&dead).join("ema.bpk"), b"x").unwrap();
        let ours = format!(".ema.bpk.tmp-{}", std::process::id());
        std::fs::write(dir.path().join(&ours), b"x").unwrap();
        std::fs::write(dir.path().join("keep.txt"), b"x").unwrap();
        let removed = remove_stale_in(dir.path()).unwrap();
        if cfg!(target_os = "linux") {
            assert_eq!(removed, vec![dead]);
        }
        assert!(dir.path().join(&ours).exists());
        assert!(dir.path().join("keep.txt").exists());
    }

    #[test]
    fn a_guard_lists_its_path_until_dropped() {
        let path = Path::new("/nonexistent/.guarded.tmp-1");
        let guard = track(path);
        assert!(is_listed(path));
        drop(guard);
        assert!(!is_listed(path));
    }

    #[test]
    fn listed_files_and_directories_are_removed() {
        // `remove_all` itself would also remove the temporaries of tests running beside this one.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(".a.tmp-1");
        std::fs::write(&file, b"x").unwrap();
        let sub = dir.path().join(".d.tmp-1");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("f"), b"x").unwrap();
        let gone = dir.path().join(".never.tmp-1");
        assert_eq!(remove_paths(&[file.clone(), sub.clone(), gone]), 2);
        assert!(!file.exists() && !sub.exists());
    }
}
