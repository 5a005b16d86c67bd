//! The learned text encoder: a caption-trained word-level tokenizer, token + position
//! embeddings and a small pre-norm transformer (Vaswani et al. 2017), trained jointly with the
//! denoiser. No downloads; the shipped demo model uses it.
//!
//! Sentence = masked mean of the final states; words = the final states; the word mask marks
//! real tokens (padding is also masked inside attention).
//!
//! Checkpoint files (docs/design.md §Checkpoints): `tokenizer.json`, `text_encoder.json` (this
//! config) and `text_encoder.safetensors` (burn's module paths, e.g.
//! `layers.0.attention.query.weight`).

use semboost_motion::limits::MAX_MODEL_PARAMS;
use std::path::Path;

use burn::config::Config;
use burn::module::Module;
use burn::nn::{
    Dropout, DropoutConfig, Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear,
    LinearConfig,
};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::activation::gelu;
use burn::tensor::{Bool, Device, Int, Tensor};

use super::attention::{padding_bias, SelfAttention, SelfAttentionConfig};
use super::caption::{read_utf8, TokenBatch};
use super::learned_tokenizer::CaptionTokenizer;
use super::pooling::masked_mean;
use super::{EncodedText, TextEncoder, TextError};
use crate::layers::ForwardRows;
use crate::TextCondition;

/// File names inside a checkpoint directory.
const TOKENIZER_FILE: &str = "tokenizer.json";
const CONFIG_FILE: &str = "text_encoder.json";
const WEIGHTS_FILE: &str = "text_encoder.safetensors";

/// Sizes of the learned encoder.
#[derive(Config, Debug)]
pub struct LearnedTextConfig {
    /// Embedding rows: the tokenizer's vocabulary size.
    pub vocab_size: usize,
    /// Width D (= Ds = Dw).
    #[config(default = 256)]
    pub d_model: usize,
    /// Attention heads; must divide D.
    #[config(default = 4)]
    pub n_heads: usize,
    /// Transformer layers.
    #[config(default = 2)]
    pub n_layers: usize,
    /// Feed-forward width.
    #[config(default = 512)]
    pub d_ff: usize,
    /// Token rows K; longer captions are truncated.
    #[config(default = 32)]
    pub max_tokens: usize,
    /// Dropout during training.
    #[config(default = 0.1)]
    pub dropout: f64,
    /// LayerNorm epsilon.
    #[config(default = 1e-5)]
    pub layer_norm_eps: f64,
}

impl LearnedTextConfig {
    /// Checks that the sizes fit together.
    pub fn validate(&self) -> Result<(), TextError> {
        let problem =
            if self.d_model == 0 || self.n_heads == 0 || !self.d_model.is_multiple_of(self.n_heads)
            {
                Some(format!(
                    "d_model {} is not a positive multiple of n_heads {}",
                    self.d_model, self.n_heads
                ))
            } else if self.max_tokens == 0 || self.vocab_size == 0 {
                Some("max_tokens and vocab_size must be positive".to_string())
            } else if self.estimated_params() > MAX_MODEL_PARAMS as f64 {
                Some(format!(
                    "about {:.3e} parameters (vocab_size × d_model + layers); at most {:.0e}",
                    self.estimated_params(),
                    MAX_MODEL_PARAMS as f64
                ))
            } else if !(0.0..1.0).contains(&self.dropout) {
                Some(format!("dropout {} is outside [0, 1)", self.dropout))
            } else {
                None
            };
        problem.map_or(Ok(()), |p| {
            Err(TextError::InvalidConfig(format!(
                "learned text encoder: {p}"
            )))
        })
    }

    /// The parameter count from the sizes alone (embeddings, attention, feed-forward, norms),
    /// checked against the limit before anything is allocated.
    pub fn estimated_params(&self) -> f64 {
        let (d, ff) = (self.d_model as f64, self.d_ff as f64);
        let layer = 4.0 * d * d + 4.0 * d + 2.0 * d * ff + ff + d + 4.0 * d;
        (self.vocab_size + self.max_tokens) as f64 * d + self.n_layers as f64 * layer + 2.0 * d
    }

    /// Random initialisation.
    pub fn init(&self, device: &Device) -> Result<LearnedTextModel, TextError> {
        self.validate()?;
        let d = self.d_model;
        let norm = || {
            LayerNormConfig::new(d)
                .with_epsilon(self.layer_norm_eps)
                .init(device)
        };
        let layers = (0..self.n_layers)
            .map(|_| LearnedTextLayer {
                attention_norm: norm(),
                attention: SelfAttentionConfig::new(d, self.n_heads).init(device),
                feed_forward_norm: norm(),
                feed_forward_in: LinearConfig::new(d, self.d_ff).init(device),
                feed_forward_out: LinearConfig::new(self.d_ff, d).init(device),
                dropout: DropoutConfig::new(self.dropout).init(),
            })
            .collect();
        Ok(LearnedTextModel {
            token_embedding: EmbeddingConfig::new(self.vocab_size, d).init(device),
            position_embedding: EmbeddingConfig::new(self.max_tokens, d).init(device),
            layers,
            final_norm: norm(),
            dropout: DropoutConfig::new(self.dropout).init(),
        })
    }
}

/// One pre-norm layer: `x + attn(norm(x))`, then `x + ff(norm(x))`.
#[derive(Module, Debug)]
pub struct LearnedTextLayer {
    /// Norm before attention.
    pub attention_norm: LayerNorm,
    /// Self-attention with padding masked.
    pub attention: SelfAttention,
    /// Norm before the feed-forward.
    pub feed_forward_norm: LayerNorm,
    /// Feed-forward expansion.
    pub feed_forward_in: Linear,
    /// Feed-forward contraction.
    pub feed_forward_out: Linear,
    /// Residual dropout.
    pub dropout: Dropout,
}

impl LearnedTextLayer {
    /// # Shapes
    /// - `x`: `(B, K, D)`, `bias`: `(B, 1, 1, K)` → `(B, K, D)`
    pub fn forward(&self, x: Tensor<3>, bias: Tensor<4>) -> Tensor<3> {
        let attended = self
            .attention
            .forward(self.attention_norm.forward(x.clone()), bias);
        let x = x + self.dropout.forward(attended);
        let hidden = gelu(
            self.feed_forward_in
                .forward_rows(self.feed_forward_norm.forward(x.clone())),
        );
        x.clone()
            + self
                .dropout
                .forward(self.feed_forward_out.forward_rows(hidden))
    }
}

/// Embeddings + transformer of the learned encoder; trainable (put it on an autodiff device
/// and into the denoiser's optimiser).
#[derive(Module, Debug)]
pub struct LearnedTextModel {
    /// Token embeddings `(vocab, D)`.
    pub token_embedding: Embedding,
    /// Learned positions `(K, D)`.
    pub position_embedding: Embedding,
    /// Transformer layers.
    pub layers: Vec<LearnedTextLayer>,
    /// Final norm.
    pub final_norm: LayerNorm,
    /// Embedding dropout.
    pub dropout: Dropout,
}

impl LearnedTextModel {
    /// Encodes token ids.
    ///
    /// # Shapes
    /// - `ids`: `(B, K)`, K ≤ `max_tokens`; `mask`: `(B, K)`, `true` at real tokens
    /// - output: sentence `(B, D)`, words `(B, K, D)`, word mask `(B, K)` (= `mask`)
    pub fn forward(&self, ids: Tensor<2, Int>, mask: Tensor<2, Bool>) -> TextCondition {
        let [batch, len] = ids.dims();
        let positions = Tensor::<1, Int>::arange(0..len as i64, &ids.device())
            .reshape([1, len])
            .repeat_dim(0, batch);
        let x = self.dropout.forward(
            self.token_embedding.forward(ids) + self.position_embedding.forward(positions),
        );
        let bias = padding_bias(mask.clone());
        let x = self
            .layers
            .iter()
            .fold(x, |x, layer| layer.forward(x, bias.clone()));
        let words = self.final_norm.forward(x);
        TextCondition {
            sentence: masked_mean(words.clone(), mask.clone()),
            words,
            word_mask: mask,
        }
    }

    /// Encodes a tokenized batch.
    pub fn forward_batch(&self, batch: &TokenBatch) -> TextCondition {
        let device = self.final_norm.gamma.device();
        self.forward(batch.ids_tensor(&device), batch.mask_tensor(&device))
    }
}

/// Tokenizer + [`LearnedTextModel`].
#[derive(Debug)]
pub struct LearnedEncoder {
    /// The caption tokenizer.
    pub tokenizer: CaptionTokenizer,
    /// The network.
    pub model: LearnedTextModel,
    /// Its sizes.
    pub config: LearnedTextConfig,
}

impl LearnedEncoder {
    /// A randomly initialised encoder whose vocabulary is `tokenizer`'s (`config.vocab_size`
    /// is overwritten with it).
    pub fn new(
        tokenizer: CaptionTokenizer,
        config: LearnedTextConfig,
        device: &Device,
    ) -> Result<Self, TextError> {
        let config = LearnedTextConfig {
            vocab_size: tokenizer.vocab_size(),
            ..config
        };
        let model = config.init(device)?;
        Ok(Self {
            tokenizer,
            model,
            config,
        })
    }

    /// Tokenizes to the encoder's K, checking every id against the embedding table.
    pub fn tokenize(&self, texts: &[&str]) -> Result<TokenBatch, TextError> {
        let batch = self.tokenizer.tokenize(texts, self.config.max_tokens)?;
        batch.check_vocab(self.config.vocab_size)?;
        Ok(batch)
    }

    /// Writes `tokenizer.json`, `text_encoder.json` and `text_encoder.safetensors` into `dir`
    /// (each file atomically).
    pub fn save(&self, dir: &Path) -> Result<(), TextError> {
        std::fs::create_dir_all(dir).map_err(|e| TextError::io(dir, e))?;
        self.tokenizer.save(&dir.join(TOKENIZER_FILE))?;
        let config_path = dir.join(CONFIG_FILE);
        let json =
            serde_json::to_string_pretty(&self.config).map_err(|e| TextError::BadConfig {
                path: config_path.clone(),
                message: e.to_string(),
            })?;
        semboost_motion::io::atomic_write_bytes(&config_path, json.as_bytes())
            .map_err(|e| TextError::io(&config_path, e))?;
        let weights_path = dir.join(WEIGHTS_FILE);
        let mut store = SafetensorsStore::from_bytes(None);
        self.model
            .save_into(&mut store)
            .map_err(|e| TextError::bad_weights(&weights_path, e.to_string()))?;
        let bytes = store
            .get_bytes()
            .map_err(|e| TextError::bad_weights(&weights_path, e.to_string()))?;
        semboost_motion::io::atomic_write_bytes(&weights_path, &bytes)
            .map_err(|e| TextError::io(&weights_path, e))
    }

    /// Loads what [`LearnedEncoder::save`] wrote; every tensor's name and shape must match the
    /// config.
    pub fn load(dir: &Path, device: &Device) -> Result<Self, TextError> {
        let tokenizer = CaptionTokenizer::from_file(&dir.join(TOKENIZER_FILE))?;
        let config_path = dir.join(CONFIG_FILE);
        let config: LearnedTextConfig =
            serde_json::from_str(&read_utf8(&config_path)?).map_err(|e| TextError::BadConfig {
                path: config_path.clone(),
                message: e.to_string(),
            })?;
        if config.vocab_size != tokenizer.vocab_size() {
            return Err(TextError::BadConfig {
                path: config_path,
                message: format!(
                    "vocab_size {} disagrees with tokenizer.json's {} words",
                    config.vocab_size,
                    tokenizer.vocab_size()
                ),
            });
        }
        let mut model = config.init(device)?;
        let weights_path = dir.join(WEIGHTS_FILE);
        if !weights_path.is_file() {
            return Err(TextError::not_found(&weights_path));
        }
        let mut store = SafetensorsStore::from_file(&weights_path);
        let result = model
            .load_from(&mut store)
            .map_err(|e| TextError::bad_weights(&weights_path, e.to_string()))?;
        if !result.missing.is_empty() || !result.errors.is_empty() {
            return Err(TextError::bad_weights(
                &weights_path,
                format!(
                    "weights do not match text_encoder.json: missing {:?}, errors {:?}",
                    result.missing, result.errors
                ),
            ));
        }
        Ok(Self {
            tokenizer,
            model,
            config,
        })
    }
}

impl TextEncoder for LearnedEncoder {
    fn name(&self) -> &'static str {
        "learned"
    }

    fn sentence_dim(&self) -> usize {
        self.config.d_model
    }

    fn word_dim(&self) -> usize {
        self.config.d_model
    }

    fn max_tokens(&self) -> usize {
        self.config.max_tokens
    }

    fn device(&self) -> Device {
        self.model.final_norm.gamma.device()
    }

    /// Differentiable when the model lives on an autodiff device.
    fn encode(&self, texts: &[&str]) -> Result<EncodedText, TextError> {
        let batch = self.tokenize(texts)?;
        let condition = self.model.forward_batch(&batch);
        Ok(EncodedText {
            condition,
            warnings: batch.warnings,
        })
    }
}
