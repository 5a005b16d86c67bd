//! All-or-nothing writing of a command's outputs (README "Errors and limits"; issue #18).
//!
//! A command with several outputs (joints and rotations, a GIF and a strip, one file per sample)
//! must not replace the first while a later one then fails. [`OutputGroup`] stages every file in a
//! hidden temporary sibling (same directory, so the final rename stays on one filesystem); only
//! [`OutputGroup::commit`] renames them over their targets, and dropping an uncommitted group
//! removes what it staged; a Ctrl-C handler removes them too ([`super::temp`]). The rules a path
//! must obey before any work are in [`super::output_paths`].

use std::path::{Path, PathBuf};

use super::output_error::OutputError;
use super::temp::{self, TempGuard};

/// Outputs staged in temporary siblings, renamed over their targets together by [`commit`].
///
/// [`commit`]: OutputGroup::commit
#[derive(Debug, Default)]
pub struct OutputGroup {
    /// (temporary sibling, target) in staging order.
    staged: Vec<(PathBuf, PathBuf)>,
    /// The staged temporaries' entries in the Ctrl-C list.
    guards: Vec<TempGuard>,
}

impl OutputGroup {
    /// An empty group.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `target`'s content to its temporary sibling with `write` (which gets that path and
    /// must create the file there). A failed `write` leaves nothing behind.
    pub fn stage<E>(
        &mut self,
        target: &Path,
        write: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<(), E> {
        let tmp = temp_sibling(target, self.staged.len());
        self.guards.push(temp::track(&tmp));
        self.staged.push((tmp.clone(), target.to_path_buf()));
        write(&tmp)
    }

    /// The targets staged so far, in order.
    pub fn targets(&self) -> impl Iterator<Item = &Path> {
        self.staged.iter().map(|(_, target)| target.as_path())
    }

    /// Renames every staged file over its target.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let staged = std::mem::take(&mut self.staged);
        for (k, (tmp, target)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, target) {
                // The files not yet renamed are still temporaries: remove them.
                for (rest, _) in &staged[k..] {
                    let _ = std::fs::remove_file(rest);
                }
                return Err(OutputError::Io {
                    path: target.clone(),
                    message: format!("cannot rename {} into place: {e}", tmp.display()),
                });
            }
        }
        Ok(staged.into_iter().map(|(_, target)| target).collect())
    }
}

impl Drop for OutputGroup {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// `dir/.name.partial-PID-K.ext`: hidden, beside the target, with the target's extension (some
/// writers pick the format from it) and a per-group index so two outputs never share one.
fn temp_sibling(path: &Path, index: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(
        ".{stem}.partial-{}-{index}{ext}",
        std::process::id()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, text: &str) -> std::io::Result<()> {
        std::fs::write(path, text)
    }

    #[test]
    fn commit_replaces_every_target() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.npy"), dir.path().join("b.gif"));
        std::fs::write(&a, "old").unwrap();
        let mut group = OutputGroup::new();
        group.stage(&a, |p| write(p, "new a")).unwrap();
        group.stage(&b, |p| write(p, "new b")).unwrap();
        assert_eq!(
            std::fs::read_to_string(&a).unwrap(),
            "old",
            "nothing replaced before commit"
        );
        assert_eq!(group.commit().unwrap(), vec![a.clone(), b.clone()]);
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            2,
            "no temporaries left"
        );
    }

    #[test]
    fn a_failed_output_leaves_earlier_targets_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let keep = dir.path().join("keep.npy");
        std::fs::write(&keep, "precious").unwrap();
        let result = (|| {
            let mut group = OutputGroup::new();
            group.stage(&keep, |p| write(p, "replacement"))?;
            group.stage(&dir.path().join("nodir/x.gif"), |p| write(p, "x"))?;
            group.commit().map_err(std::io::Error::other)
        })();
        crate::assert_err!(result, Err(_));
        assert_eq!(std::fs::read_to_string(&keep).unwrap(), "precious");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "the staged temp is gone"
        );
    }
}
