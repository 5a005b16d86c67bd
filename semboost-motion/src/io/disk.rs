//! Free space on the filesystem an output goes to, so a command that writes many files (`synth`)
//! can refuse up front instead of filling the disk (README "Errors and limits").

use std::path::Path;

/// Bytes available to this user on the filesystem holding `path` (or its nearest existing
/// ancestor); `None` where the platform or the call cannot tell.
pub fn available_bytes(path: &Path) -> Option<u64> {
    let existing = path
        .ancestors()
        .find(|p| p.exists() && !p.as_os_str().is_empty())?;
    available_at(existing)
}

#[cfg(unix)]
fn available_at(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c_path = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    let mut stats = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `c_path` is a valid NUL-terminated string and `stats` a writable statvfs.
    let rc = unsafe { libc::statvfs(c_path.as_ptr(), stats.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it filled `stats`.
    let stats = unsafe { stats.assume_init() };
    Some((stats.f_bavail as u64).saturating_mul(stats.f_frsize as u64))
}

#[cfg(not(unix))]
fn available_at(_path: &Path) -> Option<u64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_temp_dir_has_some_free_space_and_a_missing_child_resolves_to_it() {
        let dir = tempfile::tempdir().unwrap();
        let free = available_bytes(dir.path()).expect("statvfs works on unix");
        assert!(free > 0);
        let child = available_bytes(&dir.path().join("not/yet/made")).unwrap();
        // Same filesystem: the two readings agree to within what other processes wrote meanwhile.
        assert!(child.abs_diff(free) < 1 << 30, "{child} vs {free}");
    }
}
