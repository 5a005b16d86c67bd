//! Word-level caption tokenizer trained on the dataset's captions with the `tokenizers` crate
//! and saved as `tokenizer.json` inside the checkpoint (docs/design.md §Checkpoints).
//!
//! Lower-cases (and, with `canonical_subjects`, folds the subject into "a person":
//! [`super::subject`]), splits words from punctuation (`\w+|[^\w\s]+`) and maps each word to an
//! id; words outside the vocabulary become [`UNK_TOKEN`]. Padding is [`PAD_TOKEN`] (id 0).

use std::collections::HashMap;
use std::path::Path;

use burn::config::Config;
use tokenizers::models::wordlevel::{WordLevel, WordLevelTrainer};
use tokenizers::models::TrainerWrapper;
use tokenizers::pre_tokenizers::whitespace::Whitespace;
use tokenizers::{AddedToken, Tokenizer};

use super::caption::{read_utf8, validate_captions, validate_corpus, TokenBatch};
use super::hf_tokenizer::parse_tokenizer_json;
use super::subject::{caption_normalizer, is_canonical_subject_normalizer};
use super::TextError;

/// Padding token, always id 0.
pub const PAD_TOKEN: &str = "[PAD]";
/// Out-of-vocabulary token, always id 1.
pub const UNK_TOKEN: &str = "[UNK]";

/// How to train a [`CaptionTokenizer`].
#[derive(Config, Debug)]
pub struct CaptionTokenizerConfig {
    /// Largest vocabulary, special tokens included; the most frequent words win.
    #[config(default = 8192)]
    pub vocab_size: usize,
    /// Words seen fewer times than this become [`UNK_TOKEN`].
    #[config(default = 1)]
    pub min_frequency: u64,
    /// Read "somebody", "a man", "the woman" … as "a person" / "the person", in training and at
    /// inference ([`super::subject`]).
    #[config(default = false)]
    pub canonical_subjects: bool,
}

/// The learned encoder's tokenizer.
#[derive(Clone, Debug)]
pub struct CaptionTokenizer {
    inner: Tokenizer,
    pad_id: u32,
}

impl CaptionTokenizer {
    /// Trains a vocabulary on `captions`.
    pub fn train(captions: &[&str], config: &CaptionTokenizerConfig) -> Result<Self, TextError> {
        validate_corpus(captions)?;
        if config.vocab_size < 3 {
            return Err(TextError::InvalidConfig(format!(
                "tokenizer vocab_size {} leaves no room for words next to [PAD] and [UNK]",
                config.vocab_size
            )));
        }
        let model = WordLevel::builder()
            .vocab(
                HashMap::from([(PAD_TOKEN.to_string(), 0), (UNK_TOKEN.to_string(), 1)])
                    .into_iter()
                    .collect(),
            )
            .unk_token(UNK_TOKEN.to_string())
            .build()
            .map_err(|e| TextError::tokenizer(None, e))?;
        let mut tokenizer = Tokenizer::new(model);
        tokenizer.with_normalizer(Some(caption_normalizer(config.canonical_subjects)?));
        tokenizer.with_pre_tokenizer(Some(Whitespace {}));
        let trainer = WordLevelTrainer::builder()
            .vocab_size(config.vocab_size)
            .min_frequency(config.min_frequency)
            .show_progress(false)
            .special_tokens(vec![
                AddedToken::from(PAD_TOKEN, true),
                AddedToken::from(UNK_TOKEN, true),
            ])
            .build()
            .map_err(|e| TextError::tokenizer(None, e))?;
        tokenizer
            .train(
                &mut TrainerWrapper::WordLevelTrainer(trainer),
                captions.iter(),
            )
            .map_err(|e| TextError::tokenizer(None, e))?;
        Self::from_tokenizer(tokenizer, None)
    }

    /// Loads a `tokenizer.json` written by [`CaptionTokenizer::save`].
    pub fn from_file(path: &Path) -> Result<Self, TextError> {
        let json = read_utf8(path)?;
        let tokenizer = parse_tokenizer_json(&json, path)?;
        Self::from_tokenizer(tokenizer, Some(path))
    }

    fn from_tokenizer(tokenizer: Tokenizer, path: Option<&Path>) -> Result<Self, TextError> {
        let id = |token: &str| {
            tokenizer.token_to_id(token).ok_or_else(|| {
                TextError::tokenizer(path, format!("vocabulary has no {token} token"))
            })
        };
        let pad_id = id(PAD_TOKEN)?;
        id(UNK_TOKEN)?;
        Ok(Self {
            inner: tokenizer,
            pad_id,
        })
    }

    /// Writes `tokenizer.json` atomically.
    pub fn save(&self, path: &Path) -> Result<(), TextError> {
        let json = self
            .inner
            .to_string(true)
            .map_err(|e| TextError::tokenizer(Some(path), e))?;
        semboost_motion::io::atomic_write_bytes(path, json.as_bytes())
            .map_err(|e| TextError::io(path, e))
    }

    /// Vocabulary size, special tokens included (rows of the embedding table).
    pub fn vocab_size(&self) -> usize {
        self.inner.get_vocab_size(true)
    }

    /// The same vocabulary with the subject rule on ([`super::subject`]), for fine-tuning a
    /// checkpoint trained without it: the folded words keep their ids but no caption reaches
    /// them any more.
    pub fn with_canonical_subjects(mut self) -> Result<Self, TextError> {
        self.inner.with_normalizer(Some(caption_normalizer(true)?));
        Ok(self)
    }

    /// Whether the tokenizer folds subjects into "a person" ([`super::subject`]).
    pub fn canonicalizes_subjects(&self) -> bool {
        is_canonical_subject_normalizer(self.inner.get_normalizer())
    }

    /// Id of a token, if it is in the vocabulary.
    pub fn token_to_id(&self, token: &str) -> Option<u32> {
        self.inner.token_to_id(token)
    }

    /// Ids of one caption, unpadded.
    pub fn encode(&self, text: &str) -> Result<Vec<u32>, TextError> {
        let encoding = self
            .inner
            .encode(text, false)
            .map_err(|e| TextError::tokenizer(None, e))?;
        Ok(encoding.get_ids().to_vec())
    }

    /// Words of a sequence of ids, separated by spaces.
    pub fn decode(&self, ids: &[u32]) -> Result<String, TextError> {
        self.inner
            .decode(ids, true)
            .map_err(|e| TextError::tokenizer(None, e))
    }

    /// A batch padded (or truncated, with a warning) to `len` tokens.
    pub fn tokenize(&self, texts: &[&str], len: usize) -> Result<TokenBatch, TextError> {
        validate_captions(texts)?;
        let rows = texts
            .iter()
            .map(|t| self.encode(t))
            .collect::<Result<Vec<_>, _>>()?;
        let unk = self.token_to_id(UNK_TOKEN);
        let unknown: Vec<usize> = (0..rows.len())
            .filter(|&k| rows[k].iter().all(|id| Some(*id) == unk))
            .collect();
        // No end token to keep: truncation simply drops the tail.
        let mut batch = TokenBatch::from_rows(rows, len, self.pad_id, 0);
        batch.warnings.extend(
            unknown
                .into_iter()
                .map(|index| super::TextWarning::NoKnownWord { index }),
        );
        Ok(batch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trained() -> CaptionTokenizer {
        let captions = [
            "A person walks forward.",
            "a person jumps up",
            "the person walks back, then sits",
        ];
        CaptionTokenizer::train(&captions, &CaptionTokenizerConfig::new()).unwrap()
    }

    #[test]
    fn round_trips_known_words() {
        let tokenizer = trained();
        let ids = tokenizer
            .encode("The person walks forward, then jumps.")
            .unwrap();
        assert_eq!(
            tokenizer.decode(&ids).unwrap(),
            "the person walks forward , then jumps ."
        );
        assert_eq!(tokenizer.token_to_id(PAD_TOKEN), Some(0));
        assert_eq!(tokenizer.token_to_id(UNK_TOKEN), Some(1));
    }

    #[test]
    fn unknown_words_map_to_unk() {
        let tokenizer = trained();
        let unk = tokenizer.token_to_id(UNK_TOKEN).unwrap();
        let ids = tokenizer.encode("a person cartwheels").unwrap();
        assert_eq!(ids[2], unk);
        assert_ne!(ids[1], unk);
    }

    #[test]
    fn saved_file_loads_back_identically() {
        let dir = std::env::temp_dir().join(format!("semboost-tok-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("tokenizer.json");
        let tokenizer = trained();
        tokenizer.save(&path).unwrap();
        let loaded = CaptionTokenizer::from_file(&path).unwrap();
        let text = "a person walks, then sits back";
        assert_eq!(
            loaded.encode(text).unwrap(),
            tokenizer.encode(text).unwrap()
        );
        assert_eq!(loaded.vocab_size(), tokenizer.vocab_size());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn canonical_subjects_share_ids_and_survive_saving() {
        let config = CaptionTokenizerConfig::new().with_canonical_subjects(true);
        let captions = [
            "Somebody hops in place.",
            "a man walks",
            "the woman sits down",
        ];
        let tokenizer = CaptionTokenizer::train(&captions, &config).unwrap();
        assert!(tokenizer.canonicalizes_subjects());
        // The vocabulary is counted after the rule: the folded words never get an id.
        assert_eq!(tokenizer.token_to_id("somebody"), None);
        assert_eq!(tokenizer.token_to_id("man"), None);
        let hops = tokenizer.encode("a person hops").unwrap();
        assert_eq!(tokenizer.encode("Someone hops").unwrap(), hops);
        assert_eq!(tokenizer.encode("a guy hops").unwrap(), hops);
        let path =
            std::env::temp_dir().join(format!("semboost-tok-cs-{}.json", std::process::id()));
        tokenizer.save(&path).unwrap();
        let loaded = CaptionTokenizer::from_file(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(loaded.canonicalizes_subjects());
        assert_eq!(
            loaded.encode("the lady hops").unwrap(),
            tokenizer.encode("the person hops").unwrap()
        );
        assert!(!trained().canonicalizes_subjects());
    }

    #[test]
    fn a_caption_without_a_known_word_is_warned_about() {
        let tokenizer = trained();
        let batch = tokenizer
            .tokenize(&["a person walks", "\u{200b}", "!!! ???", "🕺"], 16)
            .unwrap();
        let flagged: Vec<usize> = batch
            .warnings
            .iter()
            .filter_map(|w| match w {
                super::super::TextWarning::NoKnownWord { index } => Some(*index),
                _ => None,
            })
            .collect();
        assert_eq!(flagged, [1, 2, 3]);
    }

    #[test]
    fn min_frequency_sends_rare_words_to_unk() {
        let config = CaptionTokenizerConfig::new().with_min_frequency(2);
        let tokenizer = CaptionTokenizer::train(&["walk walk run"], &config).unwrap();
        assert_eq!(tokenizer.encode("walk run").unwrap(), [2, 1]);
    }

    #[test]
    fn a_corpus_larger_than_one_commands_captions_trains() {
        // HumanML3D with enhanced lines and rotated copies has ≈ 350 000 training captions; the
        // per-command limit must not apply to the corpus.
        let count = semboost_motion::limits::MAX_CAPTIONS + 1;
        let captions: Vec<&str> = ["a person walks", "a person runs"]
            .into_iter()
            .cycle()
            .take(count)
            .collect();
        let tokenizer = CaptionTokenizer::train(&captions, &CaptionTokenizerConfig::new()).unwrap();
        assert!(tokenizer.token_to_id("runs").is_some());
    }
}
