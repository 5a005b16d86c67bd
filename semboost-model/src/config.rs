//! Config-driven choice of denoiser: a TOML-friendly [`DenoiserSpec`] (an architecture preset
//! `mdm | defe_only | sad_only | camd | ncamd` plus optional overrides) resolves to a
//! [`DenoiserConfig`], which builds an [`AnyDenoiser`] — one `Module` type the CLI and the
//! training loop hold whatever the architecture.

use std::path::Path;

use burn::module::Module;
use burn::tensor::{Bool, Device, Int, Tensor};
use semboost_enhance::limits::MAX_MODEL_PARAMS;
use serde::{Deserialize, Serialize};

use crate::batch_parallel::{camd_sharing_frames, chunk_ranges, denoise_in_chunks, DenoiseInputs};
use crate::camd::{Camd, CamdConfig, FrameEncoder, PositionalEncoding, TimeTextFusion};
use crate::denoiser::{Denoiser, TextCondition};
use crate::error::{ModelError, Result};
use crate::layers::sinusoid::SINUSOID_ROWS;
use crate::layers::{Activation, FeedForwardKind, NormKind};
use crate::mdm::{Mdm, MdmConfig};

/// Architecture presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arch {
    /// MDM baseline.
    Mdm,
    /// DEFE frame tokens, no cross-attention.
    DefeOnly,
    /// SAD decoder on plain frame embeddings.
    SadOnly,
    /// Full CAMD, additive PE (SemanticBoost `camd`).
    Camd,
    /// Full CAMD with RoPE and fusion layer (SemanticBoost `ncamd`).
    Ncamd,
}

/// The `[model]` table of a TOML config: a preset and optional overrides of any field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenoiserSpec {
    /// Preset.
    pub arch: Arch,
    /// Motion feature width F.
    pub input_feats: Option<usize>,
    /// Latent width D.
    pub latent_dim: Option<usize>,
    /// Layers.
    pub num_layers: Option<usize>,
    /// Heads.
    pub num_heads: Option<usize>,
    /// Feed-forward size.
    pub ff_size: Option<usize>,
    /// Text embedding width.
    pub text_dim: Option<usize>,
    /// MDM: honour frame masks.
    pub mask_frames: Option<bool>,
    /// CAMD: internal frame count.
    pub num_frames: Option<usize>,
    /// CAMD: `defe` or `linear`.
    pub frame_encoder: Option<FrameEncoder>,
    /// CAMD: cross-attention to words.
    pub cross_attention: Option<bool>,
    /// CAMD: `additive` or `rope`.
    pub positional: Option<PositionalEncoding>,
    /// CAMD: `add` or `layer`.
    pub fusion: Option<TimeTextFusion>,
    /// CAMD: transformer norm `rms` or `layer`.
    pub norm: Option<NormKind>,
    /// CAMD: transformer norm epsilon.
    pub norm_eps: Option<f64>,
    /// CAMD: `"swiglu"` or `{ mlp = "gelu" }`.
    pub feed_forward: Option<FeedForwardKind>,
    /// CAMD: conv biases.
    pub conv_bias: Option<bool>,
    /// CAMD: conv-block norm.
    pub conv_norm: Option<NormKind>,
    /// CAMD: conv-block norm epsilon.
    pub conv_norm_eps: Option<f64>,
    /// CAMD: conv activation.
    pub conv_activation: Option<Activation>,
    /// CAMD: conv downsampling stages.
    pub conv_down_blocks: Option<usize>,
    /// CAMD: honour the word mask in cross-attention.
    pub mask_words: Option<bool>,
}

impl DenoiserSpec {
    /// A spec with only the preset set.
    pub fn preset(arch: Arch) -> Self {
        Self {
            arch,
            input_feats: None,
            latent_dim: None,
            num_layers: None,
            num_heads: None,
            ff_size: None,
            text_dim: None,
            mask_frames: None,
            num_frames: None,
            frame_encoder: None,
            cross_attention: None,
            positional: None,
            fusion: None,
            norm: None,
            norm_eps: None,
            feed_forward: None,
            conv_bias: None,
            conv_norm: None,
            conv_norm_eps: None,
            conv_activation: None,
            conv_down_blocks: None,
            mask_words: None,
        }
    }

    /// Parses a TOML file whose `[model]` table (or whole document) is a spec.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|message| ModelError::Format {
            path: path.to_path_buf(),
            message,
        })
    }

    /// Parses TOML text: a `[model]` table if present, else the whole document.
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        let value: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let table = match value.get("model") {
            Some(toml::Value::Table(t)) => t.clone(),
            Some(_) => return Err("`model` must be a table".into()),
            None => value,
        };
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| format!("invalid [model] table: {e}"))
    }

    /// Applies the overrides to the preset.
    pub fn resolve(&self) -> Result<DenoiserConfig> {
        let config = match self.arch {
            Arch::Mdm => {
                self.reject_camd_fields()?;
                let mut c = MdmConfig::new();
                set(&mut c.input_feats, self.input_feats);
                set(&mut c.latent_dim, self.latent_dim);
                set(&mut c.num_layers, self.num_layers);
                set(&mut c.num_heads, self.num_heads);
                set(&mut c.ff_size, self.ff_size);
                set(&mut c.text_dim, self.text_dim);
                set(&mut c.mask_frames, self.mask_frames);
                DenoiserConfig::Mdm(c)
            }
            arch => {
                if self.mask_frames.is_some() {
                    return Err(ModelError::InvalidConfig(
                        "mask_frames applies to arch = \"mdm\" only".into(),
                    ));
                }
                let mut c = match arch {
                    Arch::DefeOnly => CamdConfig::defe_only(),
                    Arch::SadOnly => CamdConfig::sad_only(),
                    Arch::Ncamd => CamdConfig::ncamd(),
                    _ => CamdConfig::camd(),
                };
                set(&mut c.input_feats, self.input_feats);
                set(&mut c.latent_dim, self.latent_dim);
                set(&mut c.num_layers, self.num_layers);
                set(&mut c.num_heads, self.num_heads);
                set(&mut c.ff_size, self.ff_size);
                set(&mut c.text_dim, self.text_dim);
                set(&mut c.num_frames, self.num_frames);
                set(&mut c.frame_encoder, self.frame_encoder);
                set(&mut c.cross_attention, self.cross_attention);
                set(&mut c.positional, self.positional);
                set(&mut c.fusion, self.fusion);
                set(&mut c.norm, self.norm);
                set(&mut c.norm_eps, self.norm_eps);
                set(&mut c.feed_forward, self.feed_forward);
                set(&mut c.conv_bias, self.conv_bias);
                set(&mut c.conv_norm, self.conv_norm);
                set(&mut c.conv_norm_eps, self.conv_norm_eps);
                set(&mut c.conv_activation, self.conv_activation);
                set(&mut c.conv_down_blocks, self.conv_down_blocks);
                set(&mut c.mask_words, self.mask_words);
                DenoiserConfig::Camd(c)
            }
        };
        config.validate()?;
        Ok(config)
    }

    fn reject_camd_fields(&self) -> Result<()> {
        let camd_only = [
            ("num_frames", self.num_frames.is_some()),
            ("frame_encoder", self.frame_encoder.is_some()),
            ("cross_attention", self.cross_attention.is_some()),
            ("positional", self.positional.is_some()),
            ("fusion", self.fusion.is_some()),
            ("norm", self.norm.is_some()),
            ("norm_eps", self.norm_eps.is_some()),
            ("feed_forward", self.feed_forward.is_some()),
            ("conv_bias", self.conv_bias.is_some()),
            ("conv_norm", self.conv_norm.is_some()),
            ("conv_norm_eps", self.conv_norm_eps.is_some()),
            ("conv_activation", self.conv_activation.is_some()),
            ("conv_down_blocks", self.conv_down_blocks.is_some()),
            ("mask_words", self.mask_words.is_some()),
        ];
        let set: Vec<&str> = camd_only
            .iter()
            .filter(|(_, s)| *s)
            .map(|(n, _)| *n)
            .collect();
        if set.is_empty() {
            Ok(())
        } else {
            Err(ModelError::InvalidConfig(format!(
                "arch = \"mdm\" does not take {}",
                set.join(", ")
            )))
        }
    }
}

fn set<T>(slot: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *slot = v;
    }
}

/// A resolved denoiser configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "snake_case")]
pub enum DenoiserConfig {
    /// MDM.
    Mdm(MdmConfig),
    /// CAMD family (camd, ncamd, defe_only, sad_only and custom mixes).
    Camd(CamdConfig),
}

impl DenoiserConfig {
    /// Checks the sizes, and the model's size against
    /// [`semboost_enhance::limits::MAX_MODEL_PARAMS`] before anything is allocated.
    pub fn validate(&self) -> Result<()> {
        match self {
            DenoiserConfig::Mdm(c) => c.validate()?,
            DenoiserConfig::Camd(c) => c.validate()?,
        }
        let estimate = crate::params::estimated_params(self);
        if estimate > MAX_MODEL_PARAMS as f64 {
            return Err(ModelError::InvalidConfig(format!(
                "the model would have about {:.3e} parameters ({:.1} GB of f32 weights); at most {:.0e} are accepted (check latent_dim, num_layers, ff_size, input_feats, text_dim, num_frames)",
                estimate,
                estimate * 4.0 / 1e9,
                MAX_MODEL_PARAMS as f64
            )));
        }
        Ok(())
    }

    /// Builds a randomly initialised model.
    pub fn init(&self, device: &Device) -> Result<AnyDenoiser> {
        self.validate()?;
        Ok(match self {
            DenoiserConfig::Mdm(c) => AnyDenoiser::Mdm(c.init(device)),
            DenoiserConfig::Camd(c) => AnyDenoiser::Camd(c.init(device)),
        })
    }

    /// Builds the model and loads a reference checkpoint (safetensors or `.pth/.pt`).
    pub fn load_reference(&self, path: &Path, device: &Device) -> Result<AnyDenoiser> {
        let model = self.load_reference_map(crate::import::WeightMap::open(path)?, device)?;
        match crate::params::non_finite_param(&model) {
            Some(name) => Err(ModelError::Format {
                path: path.to_path_buf(),
                message: format!("a weight of `{name}` holds NaN or infinite values"),
            }),
            None => Ok(model),
        }
    }

    /// Builds the model and loads tensors already read from a reference checkpoint.
    pub fn load_reference_map(
        &self,
        map: crate::import::WeightMap,
        device: &Device,
    ) -> Result<AnyDenoiser> {
        Ok(match self.init(device)? {
            AnyDenoiser::Mdm(m) => AnyDenoiser::Mdm(crate::import::load_mdm(m, map, device)?),
            AnyDenoiser::Camd(m) => AnyDenoiser::Camd(crate::import::load_camd(m, map, device)?),
        })
    }
}

/// Any denoiser, as one burn module.
// One model per process: the size difference does not matter, and boxing would hide the
// variants from burn's Module derive.
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum AnyDenoiser {
    /// MDM.
    Mdm(Mdm),
    /// CAMD family.
    Camd(Camd),
}

impl AnyDenoiser {
    /// One call of the wrapped model on the whole batch.
    fn denoise_whole(&self, c: DenoiseInputs) -> Tensor<3> {
        let DenoiseInputs {
            x_t,
            timesteps,
            text,
            drop_condition,
            frame_mask,
        } = c;
        match self {
            AnyDenoiser::Mdm(m) => m.denoise(x_t, timesteps, &text, drop_condition, frame_mask),
            AnyDenoiser::Camd(m) => m.denoise(x_t, timesteps, &text, drop_condition, frame_mask),
        }
    }
}

/// On CPU backends a batch of B ≥ 2 clips is split across the worker threads
/// ([`crate::batch_parallel`]); elsewhere the wrapped model sees the whole batch.
impl Denoiser for AnyDenoiser {
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let inputs = DenoiseInputs {
            x_t,
            timesteps,
            text: text.clone(),
            drop_condition,
            frame_mask,
        };
        let Some(ranges) = chunk_ranges(&inputs.x_t, rayon::current_num_threads()) else {
            return self.denoise_whole(inputs);
        };
        if let AnyDenoiser::Camd(m) = self {
            if let Some(out) = camd_sharing_frames(m, &inputs, &ranges) {
                return out;
            }
        }
        denoise_in_chunks(&inputs, &ranges, |c, _| self.denoise_whole(c))
    }

    fn feature_dim(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.feature_dim(),
            AnyDenoiser::Camd(m) => m.feature_dim(),
        }
    }

    fn max_frames(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.max_frames(),
            AnyDenoiser::Camd(m) => m.max_frames(),
        }
    }
}

impl AnyDenoiser {
    /// Width of the sentence and word embeddings the model reads (its `embed_text` input).
    pub fn text_dim(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.embed_text.weight.val().dims()[0],
            AnyDenoiser::Camd(m) => m.embed_text.weight.val().dims()[0],
        }
    }

    /// Checks the shapes and ranges of one [`Denoiser::denoise`] call before it is made, so a
    /// bad input is an error naming it instead of a tensor-op panic deep in the forward
    /// (issue #18): `x_t (B, N, F)` with 1 ≤ N ≤ max_frames and F = feature_dim, B timesteps in
    /// `0..`[`SINUSOID_ROWS`], a text condition of batch B and width `text_dim`, and an
    /// optional `(B, N)` frame mask.
    pub fn check_inputs(
        &self,
        x_t: [usize; 3],
        timesteps: &[i64],
        text: &TextCondition,
        frame_mask: Option<[usize; 2]>,
    ) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(ModelError::InvalidInput {
                name: name.into(),
                message,
            })
        };
        let [b, n, f] = x_t;
        if b == 0 || n == 0 || n > self.max_frames() || f != self.feature_dim() {
            return bad(
                "x_t",
                format!(
                    "shape {x_t:?}; expected (B ≥ 1, 1..={} frames, {} features)",
                    self.max_frames(),
                    self.feature_dim()
                ),
            );
        }
        if timesteps.len() != b {
            return bad(
                "timesteps",
                format!("{} values for a batch of {b}", timesteps.len()),
            );
        }
        if let Some(t) = timesteps
            .iter()
            .find(|t| !(0..SINUSOID_ROWS as i64).contains(t))
        {
            return bad("timesteps", format!("{t} is outside 0..{SINUSOID_ROWS}"));
        }
        let (sentence, words, word_mask) = (
            text.sentence.dims(),
            text.words.dims(),
            text.word_mask.dims(),
        );
        let d = self.text_dim();
        if sentence != [b, d] {
            return bad(
                "text_sentence",
                format!("shape {sentence:?}; expected [{b}, {d}]"),
            );
        }
        if words[0] != b || words[2] != d || words[1] == 0 || word_mask != [b, words[1]] {
            return bad(
                "text_words",
                format!("shape {words:?} with mask {word_mask:?}; expected [{b}, K ≥ 1, {d}] and [{b}, K]"),
            );
        }
        match frame_mask {
            Some(mask) if mask != [b, n] => {
                bad("frame_mask", format!("shape {mask:?}; expected [{b}, {n}]"))
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_inputs_are_errors_before_the_forward() {
        let device = Default::default();
        let mut spec = DenoiserSpec::preset(Arch::Camd);
        spec.latent_dim = Some(32);
        spec.num_layers = Some(1);
        spec.ff_size = Some(64);
        spec.text_dim = Some(16);
        spec.num_frames = Some(40);
        let model = spec.resolve().unwrap().init(&device).unwrap();
        let text = |b: usize, k: usize, d: usize| TextCondition {
            sentence: Tensor::zeros([b, d], &device),
            words: Tensor::zeros([b, k, d], &device),
            word_mask: Tensor::<2, Int>::ones([b, k], &device).bool(),
        };
        let f = model.feature_dim();
        model
            .check_inputs([2, 40, f], &[0, 999], &text(2, 3, 16), None)
            .unwrap();
        let name_of = |r: Result<()>| match r {
            Err(ModelError::InvalidInput { name, .. }) => name,
            other => panic!("expected InvalidInput, got {other:?}"),
        };
        assert_eq!(
            name_of(model.check_inputs([2, 41, f], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 0, f], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f + 1], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, -1], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 5000], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(3, 3, 16), None)),
            "text_sentence"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(2, 3, 8), None)),
            "text_sentence"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(2, 3, 16), Some([2, 39]))),
            "frame_mask"
        );
    }

    #[test]
    fn toml_preset_with_overrides_resolves() {
        let spec = DenoiserSpec::from_toml_str(
            "[model]\narch = \"ncamd\"\nlatent_dim = 64\nfeed_forward = { mlp = \"gelu\" }\n",
        )
        .unwrap();
        let DenoiserConfig::Camd(c) = spec.resolve().unwrap() else {
            panic!("ncamd is a CAMD-family config");
        };
        assert_eq!(c.latent_dim, 64);
        assert_eq!(c.positional, PositionalEncoding::Rope);
        assert_eq!(c.feed_forward, FeedForwardKind::Mlp(Activation::Gelu));
    }

    #[test]
    fn mdm_rejects_camd_fields_and_unknown_keys() {
        let spec = DenoiserSpec::from_toml_str("arch = \"mdm\"\nfusion = \"add\"\n").unwrap();
        semboost_enhance::assert_err!(spec.resolve(), Err(crate::ModelError::InvalidConfig(m)) if m.contains("does not take fusion"));
        semboost_enhance::assert_err!(DenoiserSpec::from_toml_str("arch = \"mdm\"\nlatnt_dim = 3\n"), Err(m) if m.contains("invalid [model] table: unknown field `latnt_dim`"));
    }

    #[test]
    fn bad_sizes_are_config_errors() {
        let mut spec = DenoiserSpec::preset(Arch::Camd);
        spec.latent_dim = Some(30);
        spec.num_heads = Some(4);
        assert!(matches!(spec.resolve(), Err(ModelError::InvalidConfig(_))));
    }
}
