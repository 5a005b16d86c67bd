//! Text conditioning of a run: the learned encoder that trains with the denoiser, or a frozen
//! pretrained one (CLIP ViT-B/32 as in MDM / SemanticBoost §3.2, or MiniLM) whose embeddings
//! are computed once per caption and cached.
//!
//! A frozen encoder is *not* part of [`TextDenoiser`](super::TextDenoiser): its weights get no
//! gradients, are not in the optimiser and are not written into checkpoints — a checkpoint
//! records `[text] kind` and the resolved `weights` path, and loading it loads the encoder from
//! there (failing with the path when the files are gone).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::tensor::{Bool, Device, Tensor, TensorData};
use semboost_model::text::{
    CachedEncoder, ClipEncoder, EncodedText, MiniLmEncoder, TextEncoder, TextError, TokenBatch,
};
use semboost_model::TextCondition;

use crate::checkpoint::config::{TextEncoderKind, TextSpec};
use crate::checkpoint::model::{LearnedConditioner, TextDenoiser};
use crate::data::CaptionConditioner;
use crate::error::{DiffusionError, Result};
use crate::train::ConditionSource;

/// A pretrained encoder that stays frozen.
#[derive(Debug)]
pub enum FrozenTextEncoder {
    /// CLIP's text tower.
    Clip(ClipEncoder),
    /// all-MiniLM-L6-v2.
    MiniLm(MiniLmEncoder),
}

impl FrozenTextEncoder {
    fn inner(&self) -> &dyn TextEncoder {
        match self {
            FrozenTextEncoder::Clip(e) => e,
            FrozenTextEncoder::MiniLm(e) => e,
        }
    }
}

impl TextEncoder for FrozenTextEncoder {
    fn name(&self) -> &'static str {
        self.inner().name()
    }

    fn sentence_dim(&self) -> usize {
        self.inner().sentence_dim()
    }

    fn word_dim(&self) -> usize {
        self.inner().word_dim()
    }

    fn max_tokens(&self) -> usize {
        self.inner().max_tokens()
    }

    fn device(&self) -> Device {
        self.inner().device()
    }

    fn encode(&self, texts: &[&str]) -> std::result::Result<EncodedText, TextError> {
        self.inner().encode(texts)
    }
}

/// A frozen encoder behind its per-caption cache, shared by the batch source and generation.
pub type CachedFrozenEncoder = Arc<CachedEncoder<FrozenTextEncoder>>;

/// `[text] weights` resolved against `base` (the config file's directory, or the checkpoint's
/// for a relative path recorded there).
pub fn resolve_weights(spec: &TextSpec, base: &Path) -> Option<PathBuf> {
    spec.weights.as_ref().map(|w| {
        if w.is_absolute() {
            w.clone()
        } else {
            base.join(w)
        }
    })
}

/// Loads the frozen encoder `spec` names (weights resolved against `base`) onto `device`, behind
/// a cache. `Ok(None)` for the learned encoder.
///
/// # Errors
/// A missing weights path is named together with the kind; an encoder whose embedding width is
/// not `[text] d_model` is rejected (the denoiser's text projection is built from `d_model`).
pub fn load_frozen_encoder(
    spec: &TextSpec,
    base: &Path,
    device: &Device,
) -> Result<Option<CachedFrozenEncoder>> {
    let Some(path) = resolve_weights(spec, base) else {
        return if spec.kind.is_frozen() {
            Err(DiffusionError::config(format!(
                "[text] kind = \"{}\" needs `weights`",
                spec.kind.name()
            )))
        } else {
            Ok(None)
        };
    };
    let kind = spec.kind.name();
    if !path.exists() {
        return Err(DiffusionError::checkpoint(
            &path,
            format!("the frozen {kind} text encoder's weights are missing ([text] weights)"),
        ));
    }
    let encoder = match spec.kind {
        TextEncoderKind::Clip => ClipEncoder::load(&path, device).map(FrozenTextEncoder::Clip),
        TextEncoderKind::Minilm => {
            MiniLmEncoder::load(&path, spec.max_tokens, device).map(FrozenTextEncoder::MiniLm)
        }
        TextEncoderKind::Learned => return Ok(None),
    }
    .map_err(|e| DiffusionError::checkpoint(&path, format!("loading the {kind} encoder: {e}")))?;
    let (ds, dw) = (encoder.sentence_dim(), encoder.word_dim());
    if ds != spec.d_model || dw != spec.d_model {
        return Err(DiffusionError::config(format!(
            "[text] d_model = {} but the {kind} encoder at {} gives {ds}-wide sentence and \
             {dw}-wide word embeddings; set d_model = {ds} (both must match)",
            spec.d_model,
            path.display()
        )));
    }
    Ok(Some(Arc::new(CachedEncoder::new(encoder))))
}

/// Encodes `texts` with a frozen encoder and rebuilds the condition on `device` as constants
/// (the cache keeps host copies, so nothing of the encoder reaches the autodiff graph).
///
/// # Shapes
/// - `texts`: B captions → sentence `(B, D)`, words `(B, K, D)`, mask `(B, K)`
pub fn encode_frozen(
    encoder: &CachedEncoder<FrozenTextEncoder>,
    texts: &[&str],
    device: &Device,
) -> Result<TextCondition> {
    let encoded = encoder
        .encode(texts)
        .map_err(|e| DiffusionError::Data(Box::new(e)))?;
    let c = encoded.condition;
    let (sentence_shape, words_shape, mask_shape) =
        (c.sentence.dims(), c.words.dims(), c.word_mask.dims());
    let floats = |d: TensorData| {
        d.convert::<f32>()
            .try_into_vec::<f32>()
            .map_err(|e| DiffusionError::config(format!("text embedding read-back: {e:?}")))
    };
    let sentence = floats(c.sentence.into_data())?;
    let words = floats(c.words.into_data())?;
    let mask = c
        .word_mask
        .into_data()
        .try_into_vec_as::<bool>()
        .map_err(|e| DiffusionError::config(format!("text mask read-back: {e:?}")))?;
    Ok(TextCondition {
        sentence: Tensor::from_data(TensorData::new(sentence, sentence_shape), device),
        words: Tensor::from_data(TensorData::new(words, words_shape), device),
        word_mask: Tensor::<2, Bool>::from_data(TensorData::new(mask, mask_shape), device),
    })
}

/// Embeds captions with a frozen encoder for [`TextDenoiser`] training.
#[derive(Clone, Debug)]
pub struct FrozenConditioner {
    /// The cached encoder.
    pub encoder: CachedFrozenEncoder,
}

impl CaptionConditioner<TextDenoiser> for FrozenConditioner {
    type Condition = TextCondition;

    fn condition(&self, captions: &[&str], device: &Device) -> Result<TextCondition> {
        encode_frozen(&self.encoder, captions, device)
    }
}

/// The conditioner of a run, whichever the encoder kind.
#[derive(Clone, Debug)]
pub enum TextConditioner {
    /// Token ids for the learned encoder inside the model.
    Learned(LearnedConditioner),
    /// Cached embeddings of a frozen encoder.
    Frozen(FrozenConditioner),
}

/// What a batch carries to the train step: token ids or finished embeddings.
#[derive(Clone, Debug)]
pub enum TextInput {
    /// Encoded by the model being trained (the encoder receives gradients).
    Tokens(TokenBatch),
    /// Constant embeddings of a frozen encoder.
    Embedded(TextCondition),
}

impl ConditionSource<TextDenoiser> for TextInput {
    fn condition(&self, model: &TextDenoiser) -> TextCondition {
        match self {
            TextInput::Tokens(tokens) => model.encode(tokens),
            TextInput::Embedded(condition) => condition.clone(),
        }
    }
}

impl CaptionConditioner<TextDenoiser> for TextConditioner {
    type Condition = TextInput;

    fn condition(&self, captions: &[&str], device: &Device) -> Result<TextInput> {
        match self {
            TextConditioner::Learned(c) => c
                .condition(captions, device)
                .map(|t| TextInput::Tokens(t.0)),
            TextConditioner::Frozen(c) => c.condition(captions, device).map(TextInput::Embedded),
        }
    }
}
