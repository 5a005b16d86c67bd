//! The rules every file output obeys, checked before any work (README "Errors and limits";
//! issues #18 and #39): its folder exists and it is not itself a folder; its extension is the
//! format its writer writes (so `render IN.npy --out IN.npy` cannot write a GIF over joints);
//! no two outputs name one file, compared by canonical path (`t.npy` and `./t.npy`); and no
//! output is one of the command's inputs (the same file by device and inode, hard links
//! included).

use std::path::{Path, PathBuf};

use super::output_error::OutputError;

/// One output of a command, as [`check_outputs`] checks it.
#[derive(Clone, Copy, Debug)]
pub struct OutputSpec<'a> {
    /// The path given.
    pub path: &'a Path,
    /// The flag that named it (`--out`), for the messages.
    pub flag: &'a str,
    /// Extensions its writer writes, without the dot, any case; empty: any extension.
    pub extensions: &'a [&'a str],
}

impl<'a> OutputSpec<'a> {
    /// An output `path` given by `flag` that must end in one of `extensions`.
    pub fn new(path: &'a Path, flag: &'a str, extensions: &'a [&'a str]) -> Self {
        Self {
            path,
            flag,
            extensions,
        }
    }
}

/// Checks that `path` can be an output: its folder exists and it is not itself a folder.
pub fn check_output_path(path: &Path) -> Result<(), OutputError> {
    if path.is_dir() {
        return Err(OutputError::IsDirectory(path.to_path_buf()));
    }
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
            Err(OutputError::MissingDirectory {
                path: path.to_path_buf(),
                dir: dir.to_path_buf(),
            })
        }
        _ => Ok(()),
    }
}

/// Checks that `path` ends in one of `extensions` (any case).
pub fn check_extension(path: &Path, flag: &str, extensions: &[&str]) -> Result<(), OutputError> {
    let found = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    if extensions.is_empty() || extensions.iter().any(|e| e.eq_ignore_ascii_case(&found)) {
        return Ok(());
    }
    let dotted: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
    Err(OutputError::WrongExtension {
        path: path.to_path_buf(),
        flag: flag.to_string(),
        expected: dotted.join(" or "),
        found: if found.is_empty() {
            String::new()
        } else {
            format!(".{found}")
        },
    })
}

/// Checks every output with [`check_output_path`] and [`check_extension`], that no two name
/// one file and that none is one of `inputs`.
pub fn check_outputs(outputs: &[OutputSpec<'_>], inputs: &[&Path]) -> Result<(), OutputError> {
    let mut seen: Vec<(PathBuf, &OutputSpec<'_>)> = Vec::with_capacity(outputs.len());
    for output in outputs {
        check_output_path(output.path)?;
        check_extension(output.path, output.flag, output.extensions)?;
        let canonical = canonical_output(output.path);
        if let Some((_, first)) = seen.iter().find(|(c, _)| *c == canonical) {
            return Err(OutputError::Duplicate {
                path: output.path.to_path_buf(),
                first: format!("{} {}", first.flag, first.path.display()),
                second: format!("{} {}", output.flag, output.path.display()),
            });
        }
        if let Some(input) = inputs.iter().find(|i| same_file(output.path, i)) {
            return Err(OutputError::InputAsOutput {
                output: output.path.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
        seen.push((canonical, output));
    }
    Ok(())
}

/// The canonical form of an output path that may not exist yet: its folder canonicalised, its
/// own name kept (an existing symlink is followed, so two names of one file compare equal).
pub fn canonical_output(path: &Path) -> PathBuf {
    if let Ok(real) = path.canonicalize() {
        return real;
    }
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    match (dir.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether `a` and `b` name one file: the same device and inode when both exist, else the same
/// canonical path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    canonical_output(a) == canonical_output(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_checked_up_front() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nodir/r.npy");
        crate::assert_err!(check_output_path(&missing), Err(OutputError::MissingDirectory { dir, .. }) if dir.ends_with("nodir"));
        crate::assert_err!(
            check_output_path(dir.path()),
            Err(OutputError::IsDirectory(_))
        );
        let a = dir.path().join("a.npy");
        let b = dir.path().join("b.npy");
        let out = |p| OutputSpec::new(p, "--out", &[]);
        crate::assert_err!(
            check_outputs(&[out(&a), out(&a)], &[]),
            Err(OutputError::Duplicate { path, .. }) if *path == a
        );
        check_outputs(&[out(&a), out(&b)], &[]).unwrap();
    }

    #[test]
    fn two_spellings_of_one_output_are_a_duplicate() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let plain = dir.path().join("t.npy");
        let dotted = dir.path().join("sub/../t.npy");
        let out = |p| OutputSpec::new(p, "--out", &["npy"]);
        crate::assert_err!(
            check_outputs(&[out(&plain), out(&dotted)], &[]),
            Err(OutputError::Duplicate { .. })
        );
    }

    #[test]
    fn an_input_is_never_an_output() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.npy");
        std::fs::write(&input, b"joints").unwrap();
        let out = OutputSpec::new(&input, "--out", &["npy"]);
        crate::assert_err!(
            check_outputs(&[out], &[input.as_path()]),
            Err(OutputError::InputAsOutput { .. })
        );
        #[cfg(unix)]
        {
            let link = dir.path().join("link.npy");
            std::fs::hard_link(&input, &link).unwrap();
            let out = OutputSpec::new(&link, "--out", &["npy"]);
            crate::assert_err!(
                check_outputs(&[out], &[input.as_path()]),
                Err(OutputError::InputAsOutput { .. })
            );
        }
    }

    #[test]
    fn the_extension_must_be_the_writers_format() {
        let gif = Path::new("motion.gif");
        let err = check_extension(gif, "--out", &["npy"]).unwrap_err();
        assert!(err.to_string().contains("--out writes .npy"), "{err}");
        check_extension(Path::new("MOTION.NPY"), "--out", &["npy"]).unwrap();
        let err = check_extension(Path::new("motion"), "--strip", &["png"]).unwrap_err();
        assert!(err.to_string().contains("ends in \"\""), "{err}");
    }
}
