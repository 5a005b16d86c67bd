//! Why an output cannot be written: the one error of the output rules (README "Errors and
//! limits"; issues #18 and #39), shared by file outputs ([`super::output_paths`],
//! [`super::OutputGroup`]) and directory outputs ([`super::output_dir`]).

use std::path::PathBuf;

/// Why an output cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The folder an output would go in is missing.
    #[error("{path}: directory {dir} does not exist")]
    MissingDirectory {
        /// The output.
        path: PathBuf,
        /// Its folder.
        dir: PathBuf,
    },
    /// A file output names an existing directory.
    #[error("{0}: is a directory, expected a file path")]
    IsDirectory(PathBuf),
    /// A directory output names an existing file.
    #[error("{0}: is a file, expected a directory (semboost writes a directory of files there)")]
    NotADirectory(PathBuf),
    /// The same file is given for two outputs of one command (compared by canonical path).
    #[error("{path}: given for two outputs of one command ({first} and {second})")]
    Duplicate {
        /// The output as the second flag named it.
        path: PathBuf,
        /// How the first output named it.
        first: String,
        /// How the second output named it.
        second: String,
    },
    /// An output is also one of the command's inputs: writing it would destroy the input.
    #[error("{output}: is also the input {input}; choose another output path")]
    InputAsOutput {
        /// The output path.
        output: PathBuf,
        /// The input path it names.
        input: PathBuf,
    },
    /// The output's extension is not the format its writer writes.
    #[error("{path}: {flag} writes {expected}, but the path ends in {found:?}")]
    WrongExtension {
        /// The output.
        path: PathBuf,
        /// The flag that named it.
        flag: String,
        /// The extensions accepted, as text (".npy", ".gif or .png").
        expected: String,
        /// The extension found ("" when none).
        found: String,
    },
    /// An existing output directory holds files semboost did not write there: it is not replaced.
    #[error(
        "{dir}: exists and holds {count} file(s) semboost did not write there ({listed}); \
         move them or choose another output directory (semboost replaces a directory only when \
         it holds exactly what semboost wrote, listed in its {manifest})"
    )]
    ForeignFiles {
        /// The output directory.
        dir: PathBuf,
        /// How many foreign entries.
        count: usize,
        /// The first few, relative to `dir`, comma-separated.
        listed: String,
        /// The manifest's file name.
        manifest: &'static str,
    },
    /// A dataset's output directory already holds files (a dataset is written into a new or
    /// empty directory, never over the user's files).
    #[error("{dir}: exists and is not empty ({listed}); a dataset is written into a new or empty directory")]
    NotEmpty {
        /// The output directory.
        dir: PathBuf,
        /// The first few entries, comma-separated.
        listed: String,
    },
    /// Staging or renaming failed.
    #[error("{path}: {message}")]
    Io {
        /// The output.
        path: PathBuf,
        /// What the OS said.
        message: String,
    },
}

impl OutputError {
    /// An I/O failure on `path`.
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
