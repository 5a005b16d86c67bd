//! Per-caption cache for frozen encoders: training encodes each caption once, not every step.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use burn::tensor::{Bool, Device, Tensor, TensorData};

use super::caption::validate_captions;
use super::{EncodedText, TextEncoder, TextError, TextWarning};
use crate::TextCondition;

/// One caption's encoding, kept on the host.
#[derive(Debug)]
struct CachedRow {
    sentence: Vec<f32>,
    words: Vec<f32>,
    mask: Vec<bool>,
    /// `(tokens, kept)` when the caption was truncated.
    truncated: Option<(usize, usize)>,
}

/// Wraps a frozen [`TextEncoder`] and remembers every caption it has encoded.
///
/// Only for encoders whose weights do not change: a trained encoder's outputs would go stale.
#[derive(Debug)]
pub struct CachedEncoder<E> {
    inner: E,
    rows: Mutex<HashMap<String, Arc<CachedRow>>>,
}

impl<E: TextEncoder> CachedEncoder<E> {
    /// An empty cache in front of `inner`.
    pub fn new(inner: E) -> Self {
        Self {
            inner,
            rows: Mutex::new(HashMap::new()),
        }
    }

    /// Captions cached so far.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether nothing is cached yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The wrapped encoder.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<CachedRow>>> {
        // A panic while holding the lock cannot leave a half-inserted row (inserts are
        // single calls), so a poisoned map is still consistent.
        self.rows
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Encodes the captions not cached yet, in one batch, and stores them row by row.
    fn fill(&self, texts: &[&str]) -> Result<(), TextError> {
        let mut missing: Vec<&str> = Vec::new();
        {
            let rows = self.lock();
            for text in texts {
                if !rows.contains_key(*text) && !missing.contains(text) {
                    missing.push(text);
                }
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        let encoded = self.inner.encode(&missing)?;
        let (ds, k, dw) = (
            self.inner.sentence_dim(),
            self.inner.max_tokens(),
            self.inner.word_dim(),
        );
        let sentence = to_f32(encoded.condition.sentence.into_data())?;
        let words = to_f32(encoded.condition.words.into_data())?;
        let mask = encoded
            .condition
            .word_mask
            .into_data()
            .try_into_vec_as::<bool>()
            .map_err(data_error)?;
        let mut rows = self.lock();
        for (i, text) in missing.iter().enumerate() {
            let truncated = encoded.warnings.iter().find_map(|w| match w {
                TextWarning::Truncated {
                    index,
                    tokens,
                    kept,
                } if *index == i => Some((*tokens, *kept)),
                _ => None,
            });
            let row = CachedRow {
                sentence: sentence[i * ds..(i + 1) * ds].to_vec(),
                words: words[i * k * dw..(i + 1) * k * dw].to_vec(),
                mask: mask[i * k..(i + 1) * k].to_vec(),
                truncated,
            };
            rows.insert(text.to_string(), Arc::new(row));
        }
        Ok(())
    }
}

fn to_f32(data: TensorData) -> Result<Vec<f32>, TextError> {
    data.try_into_vec_as::<f32>().map_err(data_error)
}

fn data_error(e: impl std::fmt::Debug) -> TextError {
    TextError::InvalidConfig(format!("encoder returned unreadable tensor data: {e:?}"))
}

impl<E: TextEncoder> TextEncoder for CachedEncoder<E> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn sentence_dim(&self) -> usize {
        self.inner.sentence_dim()
    }

    fn word_dim(&self) -> usize {
        self.inner.word_dim()
    }

    fn max_tokens(&self) -> usize {
        self.inner.max_tokens()
    }

    fn device(&self) -> Device {
        self.inner.device()
    }

    fn encode(&self, texts: &[&str]) -> Result<EncodedText, TextError> {
        validate_captions(texts)?;
        self.fill(texts)?;
        let rows = self.lock();
        let picked: Vec<Arc<CachedRow>> = texts.iter().map(|t| Arc::clone(&rows[*t])).collect();
        drop(rows);
        let (b, ds, k, dw) = (
            texts.len(),
            self.sentence_dim(),
            self.max_tokens(),
            self.word_dim(),
        );
        let device = self.device();
        let sentence: Vec<f32> = picked
            .iter()
            .flat_map(|r| r.sentence.iter().copied())
            .collect();
        let words: Vec<f32> = picked
            .iter()
            .flat_map(|r| r.words.iter().copied())
            .collect();
        let mask: Vec<bool> = picked.iter().flat_map(|r| r.mask.iter().copied()).collect();
        let warnings = picked
            .iter()
            .enumerate()
            .filter_map(|(index, r)| {
                r.truncated.map(|(tokens, kept)| TextWarning::Truncated {
                    index,
                    tokens,
                    kept,
                })
            })
            .collect();
        let condition = TextCondition {
            sentence: Tensor::from_data(TensorData::new(sentence, [b, ds]), &device),
            words: Tensor::from_data(TensorData::new(words, [b, k, dw]), &device),
            word_mask: Tensor::<2, Bool>::from_data(TensorData::new(mask, [b, k]), &device),
        };
        Ok(EncodedText {
            condition,
            warnings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Encodes a caption as its length, counting how many captions it was asked for.
    struct CountingEncoder {
        calls: AtomicUsize,
    }

    impl TextEncoder for CountingEncoder {
        fn name(&self) -> &'static str {
            "counting"
        }
        fn sentence_dim(&self) -> usize {
            1
        }
        fn word_dim(&self) -> usize {
            1
        }
        fn max_tokens(&self) -> usize {
            2
        }
        fn device(&self) -> Device {
            crate::test_device()
        }
        fn encode(&self, texts: &[&str]) -> Result<EncodedText, TextError> {
            self.calls.fetch_add(texts.len(), Ordering::SeqCst);
            let b = texts.len();
            let lens: Vec<f32> = texts.iter().map(|t| t.len() as f32).collect();
            let words: Vec<f32> = lens.iter().flat_map(|&l| [l, -l]).collect();
            let device = self.device();
            Ok(EncodedText {
                condition: TextCondition {
                    sentence: Tensor::from_data(TensorData::new(lens, [b, 1]), &device),
                    words: Tensor::from_data(TensorData::new(words, [b, 2, 1]), &device),
                    word_mask: Tensor::from_data(
                        TensorData::new(vec![true; 2 * b], [b, 2]),
                        &device,
                    ),
                },
                warnings: vec![TextWarning::Truncated {
                    index: 0,
                    tokens: 9,
                    kept: 2,
                }],
            })
        }
    }

    #[test]
    fn each_caption_is_encoded_once_and_rows_keep_their_order() {
        let cache = CachedEncoder::new(CountingEncoder {
            calls: AtomicUsize::new(0),
        });
        let first = cache.encode(&["walk", "jump up"]).unwrap();
        let second = cache.encode(&["jump up", "walk", "walk", "run"]).unwrap();
        assert_eq!(cache.inner().calls.load(Ordering::SeqCst), 3);
        assert_eq!(cache.len(), 3);
        assert_eq!(
            first
                .condition
                .sentence
                .into_data()
                .try_into_vec::<f32>()
                .unwrap(),
            [4.0, 7.0]
        );
        assert_eq!(
            second
                .condition
                .sentence
                .into_data()
                .try_into_vec::<f32>()
                .unwrap(),
            [7.0, 4.0, 4.0, 3.0]
        );
        assert_eq!(second.condition.words.dims(), [4, 2, 1]);
        // The fake truncates the first caption of every batch it sees ("walk", then "run"); the
        // warnings follow those captions to their new rows.
        let indices: Vec<usize> = second
            .warnings
            .iter()
            .map(|w| match w {
                TextWarning::Truncated { index, .. } | TextWarning::NoKnownWord { index } => *index,
            })
            .collect();
        assert_eq!(indices, [1, 2, 3]);
    }
}
