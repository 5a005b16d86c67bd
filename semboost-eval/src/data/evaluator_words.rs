//! The word features an evaluator's text side reads: our hashed vectors
//! ([`WordFeatureSpec`], saved with an evaluator `semboost evaluator train` wrote) or the
//! reference's GloVe vocabulary (`glove/our_vab_*`, the official evaluator's). Both take the
//! `word/POS` tokens of HumanML3D's `texts/*.txt` lines and turn the tags into the 15-way POS
//! one-hots as `utils/word_vectorizer.py::WordVectorizer` does (VIP words take their VIP tag,
//! unknown words are `unk`/`OTHER`).

use std::sync::Arc;

use super::word_features::{fallback_tokens, WordFeatureSpec};
use crate::evaluator::{CaptionFeatures, CaptionFeaturizer, EvaluatorError, WordVectorizer};

/// Word features of an evaluator.
#[derive(Clone, Debug)]
pub enum EvaluatorWords {
    /// Hash-seeded vectors (our evaluators).
    Hashed(WordFeatureSpec),
    /// The reference's GloVe vectors (the official evaluator).
    Glove(Arc<WordVectorizer>),
}

impl EvaluatorWords {
    /// Width of the word vectors.
    pub fn dim(&self) -> usize {
        match self {
            Self::Hashed(spec) => spec.dim(),
            Self::Glove(glove) => glove.dim(),
        }
    }

    /// One line for reports: where the word vectors come from.
    pub fn describe(&self) -> String {
        match self {
            Self::Hashed(spec) => format!("hashed {}-d word vectors instead of GloVe", spec.dim()),
            Self::Glove(glove) => format!("the reference's {}-d GloVe vectors", glove.dim()),
        }
    }
}

impl CaptionFeaturizer for EvaluatorWords {
    fn d_word(&self) -> usize {
        self.dim()
    }

    /// Captions without tokens (a dataset written without POS tags) fall back to their
    /// lower-cased words tagged `OTHER`, for both kinds.
    fn featurize(&self, captions: &[(&str, &[String])]) -> Result<CaptionFeatures, EvaluatorError> {
        match self {
            Self::Hashed(spec) => spec.featurizer().featurize(captions),
            Self::Glove(glove) => {
                let owned: Vec<Option<Vec<String>>> = captions
                    .iter()
                    .map(|(text, tokens)| tokens.is_empty().then(|| fallback_tokens(text)))
                    .collect();
                let with_tokens: Vec<(&str, &[String])> = captions
                    .iter()
                    .zip(&owned)
                    .map(|(&(text, tokens), fallback)| {
                        (text, fallback.as_deref().unwrap_or(tokens))
                    })
                    .collect();
                glove.featurize(&with_tokens)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn glove() -> EvaluatorWords {
        let mut m = HashMap::new();
        for (i, w) in ["unk", "sos", "eos", "walk", "person"].iter().enumerate() {
            m.insert(w.to_string(), vec![i as f32; 2]);
        }
        EvaluatorWords::Glove(Arc::new(WordVectorizer::new(2, m).unwrap()))
    }

    #[test]
    fn glove_reads_the_lines_pos_tags() {
        let words = glove();
        let tokens = vec!["person/NOUN".to_string(), "walk/VERB".to_string()];
        let f = words.featurize(&[("a person walks", &tokens)]).unwrap();
        assert_eq!(f.cap_lens, vec![4]);
        // Row 1 is `person` with its NOUN tag (index 1 of the reference's enumerator).
        assert_eq!(&f.pos_onehot[15..30][..2], &[0.0, 1.0]);
        assert_eq!(&f.word_embs[2..4], &[4.0, 4.0]);
    }

    #[test]
    fn captions_without_tokens_use_their_words() {
        let none: Vec<String> = Vec::new();
        let f = glove().featurize(&[("Person walk", &none)]).unwrap();
        assert_eq!(f.cap_lens, vec![4]);
        assert_eq!(&f.word_embs[4..6], &[3.0, 3.0]);
        assert!(glove().describe().contains("GloVe"));
    }
}
