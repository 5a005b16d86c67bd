//! Word features of our own evaluator. The reference feeds GloVe vectors
//! (`glove/our_vab_*`, see [`crate::evaluator::WordVectorizer`]); a dataset of our own has no
//! GloVe file, so by default every word gets a fixed pseudo-random vector derived from a hash
//! of the word ("hashed word vectors": a frozen lookup table like GloVe, without its
//! semantics — the text BiGRU learns what the words mean from the contrastive loss). POS
//! one-hots and the `sos`/`eos`/`unk` wrapping are the reference's.

use std::collections::HashMap;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::evaluator::{CaptionFeatures, CaptionFeaturizer, EvaluatorError, WordVectorizer};

/// File of a saved evaluator that names its word features.
pub const WORD_FEATURES_FILE: &str = "word_features.json";
/// GloVe's width, the reference's `dim_word`.
pub const DEFAULT_WORD_DIM: usize = 300;
/// Words the caption preparation inserts itself.
const SPECIAL_WORDS: [&str; 3] = ["unk", "sos", "eos"];
/// √3: a uniform value in [−√3, √3] has unit variance, like a standardised embedding.
const UNIT_VARIANCE_HALF_WIDTH: f32 = 1.732_050_8;

/// Which word features an evaluator was trained with (saved as `word_features.json`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WordFeatureSpec {
    /// Hash-seeded unit-variance vectors of `dim` values per word.
    Hashed {
        /// Vector width.
        dim: usize,
        /// Seed mixed into every word's hash.
        seed: u64,
    },
}

impl WordFeatureSpec {
    /// Width of the word vectors.
    pub fn dim(&self) -> usize {
        match self {
            Self::Hashed { dim, .. } => *dim,
        }
    }

    /// The featurizer this spec describes.
    pub fn featurizer(&self) -> HashedWordVectors {
        match self {
            Self::Hashed { dim, seed } => HashedWordVectors::new(*dim, *seed),
        }
    }

    /// Reads `dir/word_features.json`.
    pub fn load(dir: &Path) -> Result<Self, EvaluatorError> {
        let path = dir.join(WORD_FEATURES_FILE);
        if !path.is_file() {
            return Err(EvaluatorError::Missing {
                path,
                what: "the evaluator's word-feature description (word_features.json)",
            });
        }
        let bytes = std::fs::read(&path).map_err(|source| EvaluatorError::Io {
            path: path.clone(),
            source,
        })?;
        let spec: Self = serde_json::from_slice(&bytes).map_err(|e| EvaluatorError::Malformed {
            source_name: path.display().to_string(),
            problem: e.to_string(),
        })?;
        if spec.dim() == 0 {
            return Err(EvaluatorError::Malformed {
                source_name: path.display().to_string(),
                problem: "word vectors need dim ≥ 1".into(),
            });
        }
        Ok(spec)
    }

    /// Writes `dir/word_features.json` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), EvaluatorError> {
        let path = dir.join(WORD_FEATURES_FILE);
        let json = serde_json::to_vec_pretty(self).expect("spec serialises");
        semboost_motion::io::atomic_write_bytes(&path, &json)
            .map_err(|source| EvaluatorError::Io { path, source })
    }
}

/// Hash-seeded word vectors (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HashedWordVectors {
    dim: usize,
    seed: u64,
}

/// FNV-1a, a fixed hash (std's `DefaultHasher` may change between Rust releases).
fn fnv1a(word: &str) -> u64 {
    word.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

impl HashedWordVectors {
    /// Vectors of `dim` values, seeded by `seed`.
    pub fn new(dim: usize, seed: u64) -> Self {
        Self { dim, seed }
    }

    /// The vector of one word (the same word always gets the same vector).
    pub fn vector(&self, word: &str) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(fnv1a(word) ^ self.seed);
        (0..self.dim)
            .map(|_| rng.random_range(-UNIT_VARIANCE_HALF_WIDTH..UNIT_VARIANCE_HALF_WIDTH))
            .collect()
    }

    /// A GloVe-style vectorizer over the words of `captions` (plus `unk`/`sos`/`eos`).
    fn vectorizer(&self, captions: &[(&str, &[String])]) -> Result<WordVectorizer, EvaluatorError> {
        let mut map = HashMap::new();
        let words = captions
            .iter()
            .flat_map(|(_, tokens)| tokens.iter())
            .map(|t| t.split_once('/').map_or(t.as_str(), |(w, _)| w))
            .chain(SPECIAL_WORDS);
        for word in words {
            map.entry(word.to_string())
                .or_insert_with(|| self.vector(word));
        }
        WordVectorizer::new(self.dim, map)
    }
}

/// `word/POS` tokens of a caption that has none: lower-cased words with POS `OTHER`.
pub fn fallback_tokens(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| format!("{}/OTHER", w.to_lowercase()))
        .collect()
}

impl CaptionFeaturizer for HashedWordVectors {
    fn d_word(&self) -> usize {
        self.dim
    }

    fn featurize(&self, captions: &[(&str, &[String])]) -> Result<CaptionFeatures, EvaluatorError> {
        if self.dim == 0 {
            return Err(EvaluatorError::BadInput("word vectors need dim ≥ 1".into()));
        }
        let owned: Vec<Vec<String>> = captions
            .iter()
            .map(|(text, tokens)| {
                if tokens.is_empty() {
                    fallback_tokens(text)
                } else {
                    tokens.to_vec()
                }
            })
            .collect();
        let with_tokens: Vec<(&str, &[String])> = captions
            .iter()
            .zip(&owned)
            .map(|((text, _), tokens)| (*text, tokens.as_slice()))
            .collect();
        self.vectorizer(&with_tokens)?.featurize(&with_tokens)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_are_deterministic_and_distinct() {
        let h = HashedWordVectors::new(16, 3);
        assert_eq!(h.vector("walk"), h.vector("walk"));
        assert_ne!(h.vector("walk"), h.vector("run"));
        assert_ne!(
            h.vector("walk"),
            HashedWordVectors::new(16, 4).vector("walk")
        );
        let v = h.vector("walk");
        assert!(v.iter().all(|x| x.abs() <= UNIT_VARIANCE_HALF_WIDTH));
    }

    #[test]
    fn featurizes_like_the_reference_layout() {
        let h = HashedWordVectors::new(4, 0);
        let tokens = vec!["person/NOUN".to_string(), "walk/VERB".to_string()];
        let none: Vec<String> = Vec::new();
        let f = h
            .featurize(&[("a person walks", &tokens), ("A person jumps.", &none)])
            .unwrap();
        // sos + 2 tokens + eos; sos + a person jumps + eos.
        assert_eq!(f.cap_lens, vec![4, 5]);
        assert_eq!(f.word_embs.len(), 2 * f.max_tokens * 4);
        assert_eq!(&f.word_embs[4..8], h.vector("person").as_slice());
    }

    #[test]
    fn spec_round_trips_and_rejects_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            WordFeatureSpec::load(dir.path()),
            Err(EvaluatorError::Missing { .. })
        ));
        let spec = WordFeatureSpec::Hashed { dim: 8, seed: 1 };
        spec.save(dir.path()).unwrap();
        assert_eq!(WordFeatureSpec::load(dir.path()).unwrap(), spec);
        std::fs::write(dir.path().join(WORD_FEATURES_FILE), r#"{"kind":"glove"}"#).unwrap();
        let err = WordFeatureSpec::load(dir.path()).unwrap_err();
        assert!(err.to_string().contains(WORD_FEATURES_FILE), "{err}");
    }
}
