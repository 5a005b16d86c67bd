//! Normalisation over the last axis, RMSNorm or LayerNorm by config (`camd` uses RMSNorm,
//! `ncamd`'s conv encoder LayerNorm, MDM LayerNorm).

use burn::config::Config;
use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig, RmsNorm, RmsNormConfig};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// Which normalisation a layer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormKind {
    /// `x * rsqrt(mean(x²) + eps) * weight` (weight only).
    Rms,
    /// `(x - mean) / sqrt(var + eps) * weight + bias`.
    Layer,
}

/// Configuration of a [`Norm`].
#[derive(Config, Debug)]
pub struct NormConfig {
    /// Width of the normalised axis.
    pub d_model: usize,
    /// RMSNorm or LayerNorm.
    pub kind: NormKind,
    /// Stabilising epsilon (read it from the reference config: 1e-5 and 1e-6 both occur).
    pub epsilon: f64,
}

impl NormConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> Norm {
        match self.kind {
            NormKind::Rms => Norm::Rms(
                RmsNormConfig::new(self.d_model)
                    .with_epsilon(self.epsilon)
                    .init(device),
            ),
            NormKind::Layer => Norm::Layer(
                LayerNormConfig::new(self.d_model)
                    .with_epsilon(self.epsilon)
                    .init(device),
            ),
        }
    }
}

/// RMSNorm or LayerNorm over the last axis. Checkpoint names: `weight` (and `bias` for LayerNorm).
#[derive(Module, Debug)]
pub enum Norm {
    /// RMSNorm.
    Rms(RmsNorm),
    /// LayerNorm with weight and bias.
    Layer(LayerNorm),
}

impl Norm {
    /// Normalises over the last axis.
    ///
    /// # Shapes
    /// - input: `[..., d_model]`
    /// - output: `[..., d_model]`
    pub fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        match self {
            #[cfg(feature = "flex")]
            Norm::Rms(norm) => crate::fused::rms_norm(norm, x),
            #[cfg(not(feature = "flex"))]
            Norm::Rms(norm) => norm.forward(x),
            Norm::Layer(norm) => norm.forward(x),
        }
    }
}
