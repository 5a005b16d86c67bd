//! Config-driven choice of denoiser: a TOML-friendly [`DenoiserSpec`] (an architecture preset
//! `mdm | defe_only | sad_only | camd | ncamd` plus optional overrides) resolves to a
//! [`DenoiserConfig`], which builds an [`AnyDenoiser`] (`crate::any_denoiser`).

use std::path::Path;

use burn::tensor::Device;
use semboost_motion::limits::MAX_MODEL_PARAMS;
use serde::{Deserialize, Serialize};

use crate::any_denoiser::AnyDenoiser;
use crate::camd::{CamdConfig, FrameEncoder, PositionalEncoding, TimeTextFusion};
use crate::error::{ModelError, Result};
use crate::layers::{Activation, FeedForwardKind, NormKind};
use crate::mdm::MdmConfig;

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
        let text = semboost_motion::io::read_text(path).map_err(|source| ModelError::Io {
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
    /// [`semboost_motion::limits::MAX_MODEL_PARAMS`] before anything is allocated.
    pub fn validate(&self) -> Result<()> {
        match self {
            DenoiserConfig::Mdm(c) => c.validate()?,
            DenoiserConfig::Camd(c) => c.validate()?,
        }
        let estimate = self.estimated_params();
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

    /// An upper bound on the parameter count of `config`, from its sizes alone (nothing is
    /// allocated), so a config asking for an absurd model is refused before `init` tries to allocate
    /// it (issue #18: a tiny TOML asked for 20 GB). Every layer is counted at the widest width the
    /// architecture uses (CAMD's fused 2D), so the bound is loose (≤ 8× for the presets) but safe.
    pub fn estimated_params(&self) -> f64 {
        match self {
            DenoiserConfig::Mdm(c) => {
                let (d, ff) = (c.latent_dim as f64, c.ff_size as f64);
                let layer = 4.0 * d * d + 2.0 * d * ff + 10.0 * d + ff;
                c.num_layers as f64 * layer
                    + 2.0 * (c.input_feats as f64 + 1.0) * d
                    + (c.text_dim as f64 + 1.0) * d
                    + 2.0 * d * d
                    + 4.0 * d
            }
            DenoiserConfig::Camd(c) => {
                let w = 2.0 * c.latent_dim as f64;
                let ff = (c.ff_size as f64).max(w);
                let layer = 8.0 * w * w + 3.0 * w * ff + 12.0 * w;
                let conv = (c.conv_down_blocks as f64 + 1.0) * 12.0 * w * w;
                c.num_layers as f64 * layer
                    + conv
                    + 3.0 * (c.input_feats as f64 + 1.0) * w
                    + 2.0 * (c.text_dim as f64 + 1.0) * w
                    + 2.0 * c.num_frames as f64 * w
                    + 4.0 * w * w
            }
        }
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
        match crate::finite_weights::non_finite_param(&model) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
        semboost_motion::assert_err!(spec.resolve(), Err(crate::ModelError::InvalidConfig(m)) if m.contains("does not take fusion"));
        semboost_motion::assert_err!(DenoiserSpec::from_toml_str("arch = \"mdm\"\nlatnt_dim = 3\n"), Err(m) if m.contains("invalid [model] table: unknown field `latnt_dim`"));
    }

    #[test]
    fn bad_sizes_are_config_errors() {
        let mut spec = DenoiserSpec::preset(Arch::Camd);
        spec.latent_dim = Some(30);
        spec.num_heads = Some(4);
        assert!(matches!(spec.resolve(), Err(ModelError::InvalidConfig(_))));
    }
}
