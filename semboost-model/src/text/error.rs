//! Typed errors of the text encoders.

use std::path::PathBuf;

/// Everything that can go wrong while loading or running a text encoder.
#[derive(Debug, thiserror::Error)]
pub enum TextError {
    /// `encode` was called with no captions.
    #[error("no captions to encode")]
    NoCaptions,
    /// A caption is empty or only whitespace.
    #[error("caption {index} is empty")]
    EmptyCaption {
        /// Position of the caption in the batch.
        index: usize,
    },
    /// A caption is longer than [`semboost_motion::limits::MAX_CAPTION_CHARS`].
    #[error("caption {index} has {chars} characters; at most {max} are accepted")]
    CaptionTooLong {
        /// Position of the caption in the batch.
        index: usize,
        /// Its length in characters.
        chars: usize,
        /// The limit.
        max: usize,
    },
    /// More captions than [`semboost_motion::limits::MAX_CAPTIONS`].
    #[error("{count} captions; at most {max} per command")]
    TooManyCaptions {
        /// Captions given.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A caption file's content is unusable (the message says which line or limit).
    #[error("{path}: {message}")]
    InFile {
        /// The caption file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read.
    // The I/O error is part of the message, not a `source`: `anyhow`'s `{:#}` would print it twice.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// A text file is not UTF-8.
    #[error("{path}: not valid UTF-8 (first bad byte at offset {offset})")]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// Byte offset of the first invalid sequence.
        offset: usize,
    },
    /// A weight file lacks a tensor the architecture needs.
    #[error("{path}: missing weight tensor `{name}`")]
    MissingTensor {
        /// The weight file.
        path: PathBuf,
        /// The tensor name as the checkpoint spells it.
        name: String,
    },
    /// A weight tensor's shape disagrees with the configuration.
    #[error("{path}: tensor `{name}` has shape {found:?}, the configuration expects {expected:?}")]
    ShapeMismatch {
        /// The weight file.
        path: PathBuf,
        /// The tensor name.
        name: String,
        /// Shape in the file.
        found: Vec<usize>,
        /// Shape the configuration implies.
        expected: Vec<usize>,
    },
    /// A weight file is malformed, has an unsupported dtype or matches no known layout.
    #[error("{path}: {message}")]
    BadWeights {
        /// The weight file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A configuration file is malformed or inconsistent.
    #[error("{path}: bad configuration: {message}")]
    BadConfig {
        /// The configuration file (or the checkpoint directory).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A configuration passed in code is inconsistent.
    #[error("invalid text-encoder configuration: {0}")]
    InvalidConfig(String),
    /// A tokenizer could not be loaded, trained, saved or run.
    #[error("tokenizer{}: {message}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Tokenizer {
        /// The tokenizer file, when one is involved.
        path: Option<PathBuf>,
        /// What the tokenizer library reported.
        message: String,
    },
    /// A caption produced more tokens than the vocabulary's id type holds, or a token id is out
    /// of the embedding table.
    #[error("token id {id} is outside the vocabulary of {vocab_size}")]
    TokenOutOfRange {
        /// The offending id.
        id: u32,
        /// Rows of the embedding table.
        vocab_size: usize,
    },
}

impl TextError {
    pub(crate) fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            error,
        }
    }

    /// A path that does not exist.
    pub(crate) fn not_found(path: impl Into<PathBuf>) -> Self {
        Self::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
        )
    }

    pub(crate) fn bad_weights(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::BadWeights {
            path: path.into(),
            message: message.into(),
        }
    }

    pub(crate) fn tokenizer(path: Option<&std::path::Path>, message: impl ToString) -> Self {
        Self::Tokenizer {
            path: path.map(PathBuf::from),
            message: message.to_string(),
        }
    }
}
