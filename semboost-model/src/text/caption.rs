//! Caption input: validation, caption files, and the padded token batch every encoder feeds its
//! network with.

use semboost_motion::limits::{MAX_CAPTIONS, MAX_CAPTION_CHARS};
use std::path::Path;

use burn::tensor::{Bool, Device, Int, Tensor, TensorData};

use super::TextError;

/// Something an encoder did to a caption that the caller should tell the user about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TextWarning {
    /// The caption had more tokens than the encoder's context; only the first `kept` survive
    /// (special tokens included).
    Truncated {
        /// Position of the caption in the batch.
        index: usize,
        /// Tokens the full caption needs, special tokens included.
        tokens: usize,
        /// Tokens kept.
        kept: usize,
    },
    /// No word of the caption is in the encoder's vocabulary (a zero-width space, "!!! ???", an
    /// emoji): the model is conditioned on unknown tokens alone, close to no text at all.
    NoKnownWord {
        /// Position of the caption in the batch.
        index: usize,
    },
}

impl std::fmt::Display for TextWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated {
                index,
                tokens,
                kept,
            } => write!(
                f,
                "caption {index} has {tokens} tokens; truncated to the encoder's {kept}"
            ),
            Self::NoKnownWord { index } => write!(
                f,
                "caption {index} has no word the model's vocabulary knows; it is conditioned on \
                 unknown tokens only (describe the motion in English words)"
            ),
        }
    }
}

/// Rejects an empty batch, more than [`MAX_CAPTIONS`] captions (the most one command encodes)
/// and any caption [`validate_corpus`] rejects.
pub fn validate_captions(texts: &[&str]) -> Result<(), TextError> {
    if texts.len() > MAX_CAPTIONS {
        return Err(TextError::TooManyCaptions {
            count: texts.len(),
            max: MAX_CAPTIONS,
        });
    }
    validate_corpus(texts)
}

/// Rejects an empty list, empty (or whitespace-only) captions and captions longer than
/// [`MAX_CAPTION_CHARS`], whatever their number: a training corpus (HumanML3D's captions with
/// their enhanced lines and rotated copies are ≈ 350 000) is bounded by its dataset's files.
pub fn validate_corpus(texts: &[&str]) -> Result<(), TextError> {
    if texts.is_empty() {
        return Err(TextError::NoCaptions);
    }
    for (index, text) in texts.iter().enumerate() {
        if text.trim().is_empty() {
            return Err(TextError::EmptyCaption { index });
        }
        let chars = text.chars().count();
        if chars > MAX_CAPTION_CHARS {
            return Err(TextError::CaptionTooLong {
                index,
                chars,
                max: MAX_CAPTION_CHARS,
            });
        }
    }
    Ok(())
}

/// Reads a caption file: one caption per line, blank lines skipped. The file must be UTF-8.
pub fn read_caption_file(path: &Path) -> Result<Vec<String>, TextError> {
    let text = read_utf8(path)?;
    // Editors on Windows start UTF-8 files with a byte-order mark, which is not whitespace and
    // would otherwise become part of the first caption (issue #39).
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let captions: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(String::from)
        .collect();
    if captions.is_empty() {
        return Err(TextError::InFile {
            path: path.to_path_buf(),
            message: "no caption: every line is blank".into(),
        });
    }
    let refs: Vec<&str> = captions.iter().map(String::as_str).collect();
    validate_captions(&refs).map_err(|e| TextError::InFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(captions)
}

/// Reads a whole file as UTF-8, naming the first bad byte when it is not.
pub(crate) fn read_utf8(path: &Path) -> Result<String, TextError> {
    let bytes = semboost_motion::io::read_bounded(
        path,
        semboost_motion::limits::MAX_TEXT_FILE_BYTES,
        "MAX_TEXT_FILE_BYTES",
    )
    .map_err(|e| TextError::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| TextError::NotUtf8 {
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

/// Token ids of a batch, padded to a fixed length K, with the valid-token mask.
#[derive(Clone, Debug, PartialEq)]
pub struct TokenBatch {
    /// Row-major `(B, K)` ids; padding positions hold the pad id.
    pub ids: Vec<u32>,
    /// Row-major `(B, K)`, `true` at real tokens.
    pub mask: Vec<bool>,
    /// K.
    pub len: usize,
    /// Captions that did not fit.
    pub warnings: Vec<TextWarning>,
}

impl TokenBatch {
    /// Pads (or truncates, with a warning) each row of ids to `len`.
    ///
    /// `rows[i]` must already end with whatever end token the encoder needs: truncation keeps
    /// the first `len - keep_last` ids and then the last `keep_last` ids of the row, so an
    /// end-of-text token survives.
    pub fn from_rows(rows: Vec<Vec<u32>>, len: usize, pad_id: u32, keep_last: usize) -> Self {
        let mut batch = Self {
            ids: Vec::with_capacity(rows.len() * len),
            mask: Vec::with_capacity(rows.len() * len),
            len,
            warnings: Vec::new(),
        };
        for (index, mut row) in rows.into_iter().enumerate() {
            if row.len() > len {
                batch.warnings.push(TextWarning::Truncated {
                    index,
                    tokens: row.len(),
                    kept: len,
                });
                let tail = row.split_off(row.len() - keep_last.min(len));
                row.truncate(len - tail.len());
                row.extend(tail);
            }
            let valid = row.len();
            batch.ids.extend(row);
            batch.ids.extend(std::iter::repeat_n(pad_id, len - valid));
            batch.mask.extend((0..len).map(|k| k < valid));
        }
        batch
    }

    /// Captions `rows` of the batch, without warnings (the whole batch's were reported).
    pub fn rows(&self, rows: std::ops::Range<usize>) -> Self {
        let ids = rows.start * self.len..rows.end * self.len;
        Self {
            ids: self.ids[ids.clone()].to_vec(),
            mask: self.mask[ids].to_vec(),
            len: self.len,
            warnings: Vec::new(),
        }
    }

    /// Number of captions B.
    pub fn batch_size(&self) -> usize {
        self.ids.len().checked_div(self.len).unwrap_or(0)
    }

    /// Valid tokens of each row.
    pub fn lengths(&self) -> Vec<usize> {
        self.mask
            .chunks(self.len.max(1))
            .map(|row| row.iter().filter(|m| **m).count())
            .collect()
    }

    /// The ids as a `(B, K)` integer tensor.
    pub fn ids_tensor(&self, device: &Device) -> Tensor<2, Int> {
        let ids: Vec<i64> = self.ids.iter().map(|&id| i64::from(id)).collect();
        Tensor::from_data(TensorData::new(ids, [self.batch_size(), self.len]), device)
    }

    /// The mask as a `(B, K)` bool tensor.
    pub fn mask_tensor(&self, device: &Device) -> Tensor<2, Bool> {
        Tensor::from_data(
            TensorData::new(self.mask.clone(), [self.batch_size(), self.len]),
            device,
        )
    }

    /// Fails when an id does not index an embedding table of `vocab_size` rows.
    pub fn check_vocab(&self, vocab_size: usize) -> Result<(), TextError> {
        match self.ids.iter().find(|&&id| id as usize >= vocab_size) {
            Some(&id) => Err(TextError::TokenOutOfRange { id, vocab_size }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_and_masks() {
        let batch = TokenBatch::from_rows(vec![vec![1, 2, 3], vec![4]], 4, 0, 1);
        assert_eq!(batch.ids, [1, 2, 3, 0, 4, 0, 0, 0]);
        assert_eq!(
            batch.mask,
            [true, true, true, false, true, false, false, false]
        );
        assert_eq!(batch.lengths(), [3, 1]);
        assert!(batch.warnings.is_empty());
    }

    #[test]
    fn truncation_keeps_the_end_token_and_warns() {
        let batch = TokenBatch::from_rows(vec![vec![9, 1, 2, 3, 4, 8]], 4, 0, 1);
        assert_eq!(batch.ids, [9, 1, 2, 8]);
        assert_eq!(
            batch.warnings,
            [TextWarning::Truncated {
                index: 0,
                tokens: 6,
                kept: 4
            }]
        );
    }

    #[test]
    fn empty_and_blank_captions_are_rejected() {
        assert!(matches!(validate_captions(&[]), Err(TextError::NoCaptions)));
        assert!(matches!(
            validate_captions(&["a man walks", "  \t"]),
            Err(TextError::EmptyCaption { index: 1 })
        ));
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_caption() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("prompts.txt");
        std::fs::write(&path, "\u{feff}a person walks\na person waves\n").unwrap();
        assert_eq!(
            read_caption_file(&path).unwrap(),
            ["a person walks", "a person waves"]
        );
    }

    #[test]
    fn non_utf8_caption_file_names_the_offset() {
        let dir = std::env::temp_dir().join(format!("semboost-caption-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.txt");
        std::fs::write(&path, b"a person walks\n\xff\xfe jumps\n").unwrap();
        let err = read_caption_file(&path).unwrap_err();
        assert!(
            matches!(err, TextError::NotUtf8 { offset: 15, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("bad.txt"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
