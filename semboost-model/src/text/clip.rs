//! The frozen CLIP text encoder: [`ClipTokenizer`] + [`ClipTextModel`].
//!
//! Outputs follow SemanticBoost's `MDM.clip_text_embedding` (see
//! `testdata/reference/denoisers/README.md`): sentence = `ln_final(x)[EOT] @ text_projection`
//! `(B, 512)`, words = `ln_final(x)` at all 77 positions `(B, 77, 512)`, unprojected.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use serde::Deserialize;

use super::caption::{read_utf8, TokenBatch};
use super::clip_text::{
    openai_config_from_shapes, ClipTextConfig, ClipTextModel, ClipWeightLayout,
};
use super::clip_tokenizer::ClipTokenizer;
use super::weights::WeightFile;
use super::{EncodedText, TextEncoder, TextError};
use crate::TextCondition;

/// Weight files looked for in a CLIP directory, in order.
const WEIGHT_FILE_NAMES: [&str; 3] = ["model.safetensors", "ViT-B-32.pt", "pytorch_model.bin"];

/// CLIP ViT-B/32's text tower with OpenAI's tokenizer.
#[derive(Debug)]
pub struct ClipEncoder {
    tokenizer: ClipTokenizer,
    model: ClipTextModel,
    config: ClipTextConfig,
    device: Device,
}

impl ClipEncoder {
    /// Wraps an already built tower (e.g. random weights in tests or benches).
    pub fn new(
        model: ClipTextModel,
        config: ClipTextConfig,
        device: &Device,
    ) -> Result<Self, TextError> {
        config.validate()?;
        let tokenizer = ClipTokenizer::new(config.max_position_embeddings)?;
        Ok(Self {
            tokenizer,
            model,
            config,
            device: device.clone(),
        })
    }

    /// Loads a directory holding `model.safetensors` (Hugging Face names, sizes from
    /// `config.json` when present, ViT-B/32 otherwise) or `ViT-B-32.pt` (OpenAI names, sizes
    /// read from the tensors). A path to a weight file works too.
    pub fn load(path: &Path, device: &Device) -> Result<Self, TextError> {
        let weights_path = find_weights(path)?;
        let file = WeightFile::open(&weights_path)?;
        let config = match ClipWeightLayout::detect(&file)? {
            ClipWeightLayout::OpenAi => openai_config_from_shapes(&file)?,
            ClipWeightLayout::HuggingFace => {
                let dir = weights_path.parent().unwrap_or(Path::new("."));
                hugging_face_config(&dir.join("config.json"), &file)?
            }
        };
        let model = ClipTextModel::load(&config, &file, device)?;
        Self::new(model, config, device)
    }

    /// The tokenizer.
    pub fn tokenizer(&self) -> &ClipTokenizer {
        &self.tokenizer
    }

    /// The sizes in use.
    pub fn config(&self) -> &ClipTextConfig {
        &self.config
    }

    /// The token ids the tower sees.
    pub fn tokenize(&self, texts: &[&str]) -> Result<TokenBatch, TextError> {
        let batch = self.tokenizer.tokenize(texts)?;
        batch.check_vocab(self.config.vocab_size)?;
        Ok(batch)
    }
}

impl TextEncoder for ClipEncoder {
    fn name(&self) -> &'static str {
        "clip"
    }

    fn sentence_dim(&self) -> usize {
        self.config
            .projection_dim
            .unwrap_or(self.config.hidden_size)
    }

    fn word_dim(&self) -> usize {
        self.config.hidden_size
    }

    fn max_tokens(&self) -> usize {
        self.config.max_position_embeddings
    }

    fn device(&self) -> Device {
        self.device.clone()
    }

    fn encode(&self, texts: &[&str]) -> Result<EncodedText, TextError> {
        let batch = self.tokenize(texts)?;
        let end_positions: Vec<usize> = batch.lengths().iter().map(|n| n - 1).collect();
        let (sentence, words) = self
            .model
            .forward(batch.ids_tensor(&self.device), &end_positions);
        let word_mask = batch.mask_tensor(&self.device);
        Ok(EncodedText {
            condition: TextCondition {
                sentence,
                words,
                word_mask,
            },
            warnings: batch.warnings,
        })
    }
}

fn find_weights(path: &Path) -> Result<PathBuf, TextError> {
    if path.is_file() {
        return Ok(path.to_path_buf());
    }
    if !path.is_dir() {
        return Err(TextError::not_found(path));
    }
    WEIGHT_FILE_NAMES
        .iter()
        .map(|name| path.join(name))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            TextError::bad_weights(
                path,
                format!(
                    "no CLIP weights found (looked for {})",
                    WEIGHT_FILE_NAMES.join(", ")
                ),
            )
        })
}

/// The text-tower fields of a Hugging Face `CLIPTextConfig` (top level) or `CLIPConfig`
/// (under `text_config`).
#[derive(Deserialize, Default)]
struct HfTextConfig {
    vocab_size: Option<usize>,
    hidden_size: Option<usize>,
    intermediate_size: Option<usize>,
    num_hidden_layers: Option<usize>,
    num_attention_heads: Option<usize>,
    max_position_embeddings: Option<usize>,
    projection_dim: Option<usize>,
    hidden_act: Option<String>,
    layer_norm_eps: Option<f64>,
    text_config: Option<Box<HfTextConfig>>,
}

fn hugging_face_config(path: &Path, file: &WeightFile) -> Result<ClipTextConfig, TextError> {
    let mut config = ClipTextConfig::vit_b_32();
    if path.is_file() {
        let json = read_utf8(path)?;
        let top: HfTextConfig = serde_json::from_str(&json).map_err(|e| TextError::BadConfig {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let projection = top.projection_dim;
        let text = top.text_config.map(|b| *b).unwrap_or(HfTextConfig {
            text_config: None,
            ..top
        });
        config = ClipTextConfig {
            vocab_size: text.vocab_size.unwrap_or(config.vocab_size),
            hidden_size: text.hidden_size.unwrap_or(config.hidden_size),
            intermediate_size: text.intermediate_size.unwrap_or(config.intermediate_size),
            num_hidden_layers: text.num_hidden_layers.unwrap_or(config.num_hidden_layers),
            num_attention_heads: text
                .num_attention_heads
                .unwrap_or(config.num_attention_heads),
            max_position_embeddings: text
                .max_position_embeddings
                .unwrap_or(config.max_position_embeddings),
            projection_dim: text.projection_dim.or(projection).or(config.projection_dim),
            hidden_act: text.hidden_act.unwrap_or(config.hidden_act),
            layer_norm_eps: text.layer_norm_eps.unwrap_or(config.layer_norm_eps),
        };
    }
    // `CLIPTextModel` has no projection: its pooled state is the sentence embedding.
    if !file.contains("text_projection.weight") {
        config.projection_dim = None;
    }
    config.validate().map_err(|e| TextError::BadConfig {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(config)
}
