//! The trained unit: a denoiser together with the learned text encoder that conditions it, as
//! one burn module, so one optimiser, one EMA and one weight file cover both. With a frozen
//! pretrained encoder (`[text] kind = "clip" | "minilm"`, [`super::text`]) the module holds the
//! denoiser alone.

use std::ops::Range;

use burn::module::Module;
use burn::tensor::{Bool, Device, Int, Tensor};
use semboost_model::text::{CaptionTokenizer, LearnedTextConfig, LearnedTextModel, TokenBatch};
use semboost_model::{AnyDenoiser, Denoiser, TextCondition};

use crate::checkpoint::config::{ExperimentConfig, TextSpec};
use crate::data::CaptionConditioner;
use crate::error::{DiffusionError, Result};
use crate::train::ConditionSource;

/// Denoiser + learned text encoder (module paths `denoiser.*` and `text.*`).
#[derive(Module, Debug)]
pub struct TextDenoiser {
    /// The motion denoiser (MDM / DEFE-only / SAD-only / CAMD).
    pub denoiser: AnyDenoiser,
    /// The caption encoder trained with it; `None` when a frozen encoder conditions the
    /// denoiser from outside (its weights are then neither trained nor saved here).
    pub text: Option<LearnedTextModel>,
}

impl TextDenoiser {
    /// A randomly initialised model for `config` with a vocabulary of `vocab_size` words
    /// (ignored for a frozen encoder kind).
    pub fn init(config: &ExperimentConfig, vocab_size: usize, device: &Device) -> Result<Self> {
        let denoiser = config
            .resolved_model()
            .resolve()
            .and_then(|c| c.init(device))
            .map_err(|e| DiffusionError::config(format!("[model]: {e}")))?;
        if denoiser.max_frames() < config.data.max_motion_length {
            return Err(DiffusionError::config(format!(
                "[data] max_motion_length = {} exceeds the model's window of {} frames",
                config.data.max_motion_length,
                denoiser.max_frames()
            )));
        }
        let text = if config.text.kind.is_frozen() {
            None
        } else {
            Some(
                learned_config(&config.text, vocab_size)
                    .init(device)
                    .map_err(|e| DiffusionError::config(format!("[text]: {e}")))?,
            )
        };
        Ok(Self { denoiser, text })
    }

    /// Whether the model carries its own (learned) text encoder.
    pub fn has_learned_encoder(&self) -> bool {
        self.text.is_some()
    }

    /// Encodes a tokenized batch with the learned encoder.
    ///
    /// # Shapes
    /// - `tokens`: B rows of K ids → sentence `(B, D)`, words `(B, K, D)`, mask `(B, K)`
    ///
    /// # Panics
    /// When the model has no learned encoder (a frozen-encoder run): encode captions with
    /// [`LoadedModel::encode_texts`](super::LoadedModel::encode_texts) instead, which covers
    /// both kinds.
    pub fn encode(&self, tokens: &TokenBatch) -> TextCondition {
        self.text
            .as_ref()
            .expect("TextDenoiser::encode needs the learned text encoder; this model is conditioned by a frozen encoder (use LoadedModel::encode_texts)")
            .forward_batch(tokens)
    }
}

/// The learned encoder's sizes from the `[text]` table.
pub fn learned_config(spec: &TextSpec, vocab_size: usize) -> LearnedTextConfig {
    LearnedTextConfig::new(vocab_size)
        .with_d_model(spec.d_model)
        .with_n_heads(spec.n_heads)
        .with_n_layers(spec.n_layers)
        .with_d_ff(spec.d_ff)
        .with_max_tokens(spec.max_tokens)
        .with_dropout(spec.dropout)
}

impl Denoiser for TextDenoiser {
    /// # Shapes
    /// As [`Denoiser::denoise`]: `x_t` `(B, N, F)` → `(B, N, F)`.
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        self.denoiser
            .denoise(x_t, timesteps, text, drop_condition, frame_mask)
    }

    fn feature_dim(&self) -> usize {
        self.denoiser.feature_dim()
    }

    fn max_frames(&self) -> usize {
        self.denoiser.max_frames()
    }
}

/// Token ids of a batch; the train step encodes them with the model being trained, so the
/// text encoder receives gradients.
#[derive(Clone, Debug)]
pub struct TokenCondition(pub TokenBatch);

impl ConditionSource<TextDenoiser> for TokenCondition {
    fn condition(&self, model: &TextDenoiser) -> TextCondition {
        model.encode(&self.0)
    }

    fn condition_rows(&self, model: &TextDenoiser, rows: Range<usize>) -> TextCondition {
        if rows.end <= self.0.batch_size() {
            model.encode(&self.0.rows(rows))
        } else {
            // Too few captions: encoded whole, so the loss reports the mismatch as an error.
            model.encode(&self.0)
        }
    }

    fn splits(&self, model: &TextDenoiser) -> bool {
        model
            .text
            .as_ref()
            .is_none_or(|text| text.dropout.prob == 0.0)
    }
}

/// Tokenizes captions for [`TextDenoiser`] training.
#[derive(Clone, Debug)]
pub struct LearnedConditioner {
    /// The vocabulary.
    pub tokenizer: CaptionTokenizer,
    /// Token rows K.
    pub max_tokens: usize,
}

impl CaptionConditioner<TextDenoiser> for LearnedConditioner {
    type Condition = TokenCondition;

    fn condition(&self, captions: &[&str], _device: &Device) -> Result<TokenCondition> {
        let batch = self
            .tokenizer
            .tokenize(captions, self.max_tokens)
            .map_err(|e| DiffusionError::Data(Box::new(e)))?;
        batch
            .check_vocab(self.tokenizer.vocab_size())
            .map_err(|e| DiffusionError::Data(Box::new(e)))?;
        Ok(TokenCondition(batch))
    }
}
