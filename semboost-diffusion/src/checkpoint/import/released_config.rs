//! The official config files of the released models, read by their own keys:
//!
//! - SemanticBoost `mdm/sample_config.json`, then the settings `Predictor.__init__`
//!   (`mdm/sample.py`) applies per mode: `camd` / `camd-augment` → `llama_decoder_static`,
//!   `encode_full = 2`, `txt_tokens = 1`, `rep = "smr"`, no conv bias, RMSNorm, SiLU, SwiGLU;
//!   `ncamd` / `ncamd-augment` → `llama_decoder_rope`, `txt_tokens = 2`, conv bias, LayerNorm,
//!   ReLU, SwiGLU. The mode wins over the file, as in the repo.
//! - MDM `args.json` (`utils/model_util.py::get_model_args`): `arch`, `layers`, `latent_dim`,
//!   `dataset`, `text_encoder_type`, `mask_frames`, `emb_trans_dec`, …; `ff_size = 1024` and
//!   `num_heads = 4` are fixed there, so `ff_size` / `heads` keys (SemanticBoost's names) are
//!   honoured only when present.
//!
//! Every key this reads is checked; a value the model code has no equivalent for (another
//! `arch`, `dataset = "kit"`, `rep`, BERT text, prefix completion, …) is an error naming the key
//! and the value, never a silent default.

use std::path::{Path, PathBuf};

use semboost_model::layers::{Activation, FeedForwardKind, NormKind};
use semboost_model::{Arch, DenoiserSpec};
use semboost_motion::features::{FEATURE_DIM_263, FEATURE_DIM_269};
use serde_json::{Map, Value};

use crate::error::{DiffusionError, Result};
use crate::schedule::BetaSchedule;

/// The pe table length both repos build (`PositionalEncoding(max_len=5000)`).
const PE_MAX_LEN: u64 = 5000;
/// MDM's hard-wired sizes (`get_model_args`).
const MDM_FF_SIZE: usize = 1024;
const MDM_HEADS: usize = 4;

/// Which released model family a config belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReleasedFamily {
    /// blackgold3/SemanticBoost with a `Predictor` mode.
    SemanticBoost(SemanticBoostMode),
    /// GuyTevet/motion-diffusion-model.
    Mdm,
}

/// `Predictor(mode=…)` of SemanticBoost's `mdm/sample.py`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SemanticBoostMode {
    /// `camd`: `weights/refined_decoder_norm.pth`.
    Camd,
    /// `camd-augment`: the rotation-augmented `camd` weights.
    CamdAugment,
    /// `ncamd` (the repo default): `weights/llama_decoder_norm.pth`.
    Ncamd,
    /// `ncamd-augment`.
    NcamdAugment,
}

impl SemanticBoostMode {
    /// Parses a mode name as `Predictor` spells it.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "camd" => Self::Camd,
            "camd-augment" => Self::CamdAugment,
            "ncamd" => Self::Ncamd,
            "ncamd-augment" => Self::NcamdAugment,
            _ => return None,
        })
    }

    /// The name `Predictor` uses.
    pub fn name(self) -> &'static str {
        match self {
            Self::Camd => "camd",
            Self::CamdAugment => "camd-augment",
            Self::Ncamd => "ncamd",
            Self::NcamdAugment => "ncamd-augment",
        }
    }

    fn is_rope(self) -> bool {
        matches!(self, Self::Ncamd | Self::NcamdAugment)
    }
}

/// What a released config says about the model, its diffusion and its sampling.
#[derive(Clone, Debug)]
pub struct ReleasedConfig {
    /// The denoiser (text width still to be filled from the weights).
    pub model: DenoiserSpec,
    /// Feature width: 269 (`rep = "smr"`) or 263 (`t2m`, HumanML3D).
    pub features: usize,
    /// Frames the model was trained on (CAMD pads to it; MDM's `num_frames` is a data crop).
    pub max_frames: usize,
    /// `diffusion_steps`.
    pub diffusion_steps: usize,
    /// `noise_schedule`.
    pub schedule: BetaSchedule,
    /// `cond_mask_prob`.
    pub cond_mask_prob: f64,
    /// `guidance_param` (SemanticBoost; MDM samples with 2.5 by default).
    pub guidance: f32,
}

fn bad(path: &Path, key: &str, message: impl std::fmt::Display) -> DiffusionError {
    DiffusionError::checkpoint(path, format!("key `{key}`: {message}"))
}

/// Typed reads of one JSON object, every error naming the file and the key.
struct Keys<'a> {
    path: &'a Path,
    map: &'a Map<String, Value>,
}

impl Keys<'_> {
    fn value(&self, key: &str) -> Option<&Value> {
        self.map.get(key).filter(|v| !v.is_null())
    }

    fn usize(&self, key: &str) -> Result<Option<usize>> {
        self.value(key)
            .map(|v| {
                v.as_u64()
                    .filter(|&n| n > 0)
                    .and_then(|n| usize::try_from(n).ok())
                    .ok_or_else(|| {
                        bad(
                            self.path,
                            key,
                            format!("expected a positive integer, got {v}"),
                        )
                    })
            })
            .transpose()
    }

    fn required_usize(&self, key: &str) -> Result<usize> {
        self.usize(key)?
            .ok_or_else(|| bad(self.path, key, "missing (a positive integer)"))
    }

    fn bool(&self, key: &str) -> Result<Option<bool>> {
        self.value(key)
            .map(|v| {
                v.as_bool()
                    .ok_or_else(|| bad(self.path, key, format!("expected true or false, got {v}")))
            })
            .transpose()
    }

    fn f64(&self, key: &str) -> Result<Option<f64>> {
        self.value(key)
            .map(|v| {
                v.as_f64()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(self.path, key, format!("expected a number, got {v}")))
            })
            .transpose()
    }

    fn str(&self, key: &str) -> Result<Option<&str>> {
        self.value(key)
            .map(|v| {
                v.as_str()
                    .ok_or_else(|| bad(self.path, key, format!("expected a string, got {v}")))
            })
            .transpose()
    }

    /// A string key that must be one of `allowed` when present.
    fn one_of(&self, key: &str, allowed: &[&str]) -> Result<Option<&str>> {
        match self.str(key)? {
            Some(v) if !allowed.contains(&v) => Err(bad(
                self.path,
                key,
                format!(
                    "unsupported value \"{v}\" (supported: {})",
                    allowed.join(", ")
                ),
            )),
            other => Ok(other),
        }
    }

    /// A key that, when present, must equal `expected` (a feature semboost lacks otherwise).
    fn require(&self, key: &str, expected: &Value, why: &str) -> Result<()> {
        match self.value(key) {
            Some(v) if v != expected => Err(bad(
                self.path,
                key,
                format!("unsupported value {v} (only {expected}: {why})"),
            )),
            _ => Ok(()),
        }
    }
}

/// Reads `path` (a `sample_config.json` or `args.json`) for `family`.
pub fn read_released_config(path: &Path, family: ReleasedFamily) -> Result<ReleasedConfig> {
    let text =
        semboost_motion::io::read_text(path).map_err(|e| DiffusionError::checkpoint(path, e))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| DiffusionError::checkpoint(path, format!("not valid JSON: {e}")))?;
    let map = value
        .as_object()
        .ok_or_else(|| DiffusionError::checkpoint(path, "expected a JSON object of settings"))?;
    let keys = Keys { path, map };
    match family {
        ReleasedFamily::SemanticBoost(mode) => semanticboost(&keys, mode),
        ReleasedFamily::Mdm => mdm(&keys),
    }
}

fn diffusion(keys: &Keys) -> Result<(usize, BetaSchedule, f64)> {
    let steps = keys.usize("diffusion_steps")?.unwrap_or(1000);
    let schedule = match keys.one_of("noise_schedule", &["cosine", "linear"])? {
        Some("linear") => BetaSchedule::Linear,
        _ => BetaSchedule::Cosine,
    };
    // Our DDPM uses the posterior variance β̃ (`sigma_small`); DDIM does not use it at all.
    keys.require(
        "sigma_small",
        &Value::Bool(true),
        "semboost's DDPM samples with the small posterior variance",
    )?;
    let cond_mask_prob = keys.f64("cond_mask_prob")?.unwrap_or(0.1);
    if !(0.0..1.0).contains(&cond_mask_prob) {
        return Err(bad(
            keys.path,
            "cond_mask_prob",
            "expected a value in [0, 1)",
        ));
    }
    keys.require(
        "unconstrained",
        &Value::Bool(false),
        "semboost's models are text-conditioned",
    )?;
    Ok((steps, schedule, cond_mask_prob))
}

fn semanticboost(keys: &Keys, mode: SemanticBoostMode) -> Result<ReleasedConfig> {
    // Validate what the file says even where the mode overrides it: a typo is still reported.
    keys.one_of("arch", &["llama_decoder_static", "llama_decoder_rope"])?;
    keys.one_of("rep", &["smr", "t2m"])?;
    keys.one_of("conv_norm", &["rmsnorm", "layernorm"])?;
    keys.one_of("conv_activate", &["silu", "relu"])?;
    keys.one_of("trans_activate", &["swiglu"])?;
    keys.one_of("dataset", &["humanml"])?;
    keys.bool("conv_bias")?;
    keys.require("encode_full", &Value::from(2), "CAMD's DEFE frame encoder")?;
    keys.usize("txt_tokens")?;
    keys.require("control_signal", &Value::Null, "no control signals")?;
    let (diffusion_steps, schedule, cond_mask_prob) = diffusion(keys)?;
    let num_frames = keys.usize("num_frames")?.unwrap_or(196);
    let mut model = DenoiserSpec::preset(if mode.is_rope() {
        Arch::Ncamd
    } else {
        Arch::Camd
    });
    model.latent_dim = Some(keys.required_usize("latent_dim")?);
    model.num_layers = Some(keys.required_usize("layers")?);
    model.num_heads = Some(keys.required_usize("heads")?);
    model.ff_size = Some(keys.required_usize("ff_size")?);
    model.num_frames = Some(num_frames);
    // What Predictor.__init__ sets for the mode (the presets carry the eps values).
    model.feed_forward = Some(FeedForwardKind::Swiglu);
    if mode.is_rope() {
        model.conv_bias = Some(true);
        model.conv_norm = Some(NormKind::Layer);
        model.conv_activation = Some(Activation::Relu);
    } else {
        model.conv_bias = Some(false);
        model.conv_norm = Some(NormKind::Rms);
        model.conv_activation = Some(Activation::Silu);
    }
    let guidance = keys.f64("guidance_param")?.unwrap_or(2.5) as f32;
    Ok(ReleasedConfig {
        model,
        // Every Predictor mode but `mdm` sets rep = "smr".
        features: FEATURE_DIM_269,
        max_frames: num_frames,
        diffusion_steps,
        schedule,
        cond_mask_prob,
        guidance,
    })
}

fn mdm(keys: &Keys) -> Result<ReleasedConfig> {
    keys.one_of("arch", &["trans_enc"])?;
    keys.one_of("dataset", &["humanml"])?;
    keys.one_of("text_encoder_type", &["clip"])?;
    keys.one_of("emb_policy", &["add"])?;
    keys.require(
        "emb_trans_dec",
        &Value::Bool(false),
        "trans_enc has no decoder",
    )?;
    keys.require(
        "pos_embed_max_len",
        &Value::from(PE_MAX_LEN),
        "the 5000-row pe table",
    )?;
    for key in ["pred_len", "context_len"] {
        keys.require(key, &Value::from(0), "prefix completion is not supported")?;
    }
    keys.require(
        "multi_target_cond",
        &Value::Bool(false),
        "no target conditions",
    )?;
    let (diffusion_steps, schedule, cond_mask_prob) = diffusion(keys)?;
    let mut model = DenoiserSpec::preset(Arch::Mdm);
    model.latent_dim = Some(keys.required_usize("latent_dim")?);
    model.num_layers = Some(keys.required_usize("layers")?);
    model.num_heads = Some(keys.usize("heads")?.unwrap_or(MDM_HEADS));
    model.ff_size = Some(keys.usize("ff_size")?.unwrap_or(MDM_FF_SIZE));
    model.mask_frames = Some(keys.bool("mask_frames")?.unwrap_or(false));
    Ok(ReleasedConfig {
        model,
        features: FEATURE_DIM_263,
        // HumanML3D's longest clip; MDM's pe table itself allows 4999 frames.
        max_frames: 196,
        diffusion_steps,
        schedule,
        cond_mask_prob,
        guidance: 2.5,
    })
}

/// A path made absolute against the current directory (recorded in `config.toml`).
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(family: ReleasedFamily, json: &str) -> Result<ReleasedConfig> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.json");
        std::fs::write(&path, json).unwrap();
        read_released_config(&path, family)
    }

    const SB: &str = r#"{"layers": 8, "heads": 4, "ff_size": 1024, "latent_dim": 512,
        "arch": "llama_decoder_static", "encode_full": 2, "txt_tokens": 1, "rep": "smr",
        "noise_schedule": "cosine", "diffusion_steps": 1000, "sigma_small": true,
        "guidance_param": 2.5, "cond_mask_prob": 0.1, "num_frames": 196, "control_signal": null}"#;

    #[test]
    fn mode_decides_the_architecture_as_predictor_does() {
        let camd = parse(ReleasedFamily::SemanticBoost(SemanticBoostMode::Camd), SB).unwrap();
        assert_eq!(camd.model.arch, Arch::Camd);
        assert_eq!(camd.model.conv_norm, Some(NormKind::Rms));
        assert_eq!(camd.features, 269);
        let ncamd = parse(ReleasedFamily::SemanticBoost(SemanticBoostMode::Ncamd), SB).unwrap();
        assert_eq!(ncamd.model.arch, Arch::Ncamd);
        assert_eq!(ncamd.model.conv_bias, Some(true));
        assert_eq!(ncamd.model.latent_dim, Some(512));
    }

    #[test]
    fn unsupported_values_name_the_key_and_value() {
        let sb = ReleasedFamily::SemanticBoost(SemanticBoostMode::Camd);
        let err = parse(sb, &SB.replace("\"cosine\"", "\"sqrt\""))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("noise_schedule") && err.contains("sqrt"),
            "{err}"
        );
        let err = parse(
            ReleasedFamily::Mdm,
            r#"{"arch": "trans_dec", "layers": 8, "latent_dim": 512}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("`arch`") && err.contains("trans_dec"), "{err}");
        let err = parse(
            ReleasedFamily::Mdm,
            r#"{"dataset": "kit", "layers": 8, "latent_dim": 512}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("dataset") && err.contains("kit"), "{err}");
        let err = parse(sb, &SB.replace("\"layers\": 8", "\"layers\": 0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("`layers`"), "{err}");
    }

    #[test]
    fn mdm_sizes_default_as_get_model_args() {
        let m = parse(
            ReleasedFamily::Mdm,
            r#"{"arch": "trans_enc", "layers": 8, "latent_dim": 512}"#,
        )
        .unwrap();
        assert_eq!(m.model.ff_size, Some(1024));
        assert_eq!(m.model.num_heads, Some(4));
        assert_eq!(m.features, 263);
        assert_eq!(m.model.mask_frames, Some(false));
    }
}
