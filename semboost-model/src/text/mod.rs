//! Text encoders: captions → the [`TextCondition`] a denoiser attends to (docs/design.md §Denoiser
//! contract; SemanticBoost §3.2 conditions on CLIP's sentence embedding *and* its per-token
//! embeddings).
//!
//! - [`ClipEncoder`]: CLIP ViT-B/32's text tower, the paper's encoder (frozen).
//! - [`MiniLmEncoder`]: all-MiniLM-L6-v2, the pretrained encoder a registry ships offline
//!   (`scripts/fetch-minilm.sh`; frozen).
//! - [`LearnedEncoder`]: a word-level tokenizer trained on the captions plus a small
//!   transformer trained jointly with the denoiser (no downloads).
//!
//! Frozen encoders are wrapped in [`CachedEncoder`] during training so each caption is encoded
//! once, not every step.

mod attention;
mod bert;
mod cache;
mod caption;
mod clip;
mod clip_text;
mod clip_tokenizer;
mod error;
mod hf_tokenizer;
mod learned;
mod learned_tokenizer;
mod minilm;
mod pooling;
pub mod subject;
mod weights;

use burn::tensor::Device;

pub use attention::{causal_bias, padding_bias, SelfAttention, SelfAttentionConfig, MASKED_SCORE};
pub use bert::{BertConfig, BertLayer, BertModel};
pub use cache::CachedEncoder;
pub use caption::{read_caption_file, validate_captions, validate_corpus, TextWarning, TokenBatch};
pub use clip::ClipEncoder;
pub use clip_text::{ClipLayer, ClipTextConfig, ClipTextModel, ClipWeightLayout};
pub use clip_tokenizer::{ClipTokenizer, CLIP_CONTEXT_LENGTH};
pub use error::TextError;
pub use hf_tokenizer::{load_tokenizer, tokenize_batch};
pub use learned::{LearnedEncoder, LearnedTextConfig, LearnedTextLayer, LearnedTextModel};
pub use learned_tokenizer::{CaptionTokenizer, CaptionTokenizerConfig, PAD_TOKEN, UNK_TOKEN};
pub use minilm::{MiniLmEncoder, MINILM_DEFAULT_TOKENS};
pub use pooling::{masked_mean, take_positions};
pub use weights::{Loader, WeightFile};

use crate::TextCondition;

/// The output of [`TextEncoder::encode`]: the condition plus what happened to the captions.
#[derive(Clone, Debug)]
pub struct EncodedText {
    /// Sentence `(B, Ds)`, words `(B, K, Dw)`, word mask `(B, K)`.
    pub condition: TextCondition,
    /// Captions that were truncated (the caller decides how to tell the user).
    pub warnings: Vec<TextWarning>,
}

/// Captions → [`TextCondition`].
///
/// Object-safe so the CLI and the training loop can pick an encoder at run time.
pub trait TextEncoder {
    /// Short name (`clip`, `minilm`, `learned`).
    fn name(&self) -> &'static str;

    /// Width Ds of the sentence embedding.
    fn sentence_dim(&self) -> usize;

    /// Width Dw of the per-token embeddings.
    fn word_dim(&self) -> usize;

    /// Token rows K of every output (77 for CLIP); longer captions are truncated.
    fn max_tokens(&self) -> usize;

    /// The device the outputs live on.
    fn device(&self) -> Device;

    /// Encodes a batch of captions.
    ///
    /// # Shapes
    /// - `texts`: B non-empty captions
    /// - output: sentence `(B, Ds)`, words `(B, K, Dw)`, word mask `(B, K)`
    ///
    /// # Errors
    /// [`TextError::NoCaptions`] for an empty batch, [`TextError::EmptyCaption`] for a blank
    /// caption, [`TextError::Tokenizer`] when tokenization fails.
    fn encode(&self, texts: &[&str]) -> Result<EncodedText, TextError>;
}
