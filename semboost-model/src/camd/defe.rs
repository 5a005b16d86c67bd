//! DEFE, the Dynamic-Enrich Feature Encoder (paper §3.2): the conv encoder's global motion token
//! is concatenated to every frame embedding, fused by one 2D-wide [`RefinedLayer`] (no positional
//! encoding) and compressed back to D (`encode_compress.{0,1}`).

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor};

use super::conv_encoder::{ConvEncoder, ConvEncoderConfig};
use crate::layers::ForwardRows;
use crate::layers::{RefinedLayer, RefinedLayerConfig};

/// Configuration of a [`Defe`].
#[derive(Config, Debug)]
pub struct DefeConfig {
    /// The conv encoder.
    pub conv: ConvEncoderConfig,
    /// The 2D-wide fusion layer (`d_model` = 2·latent, no cross-attention, no RoPE).
    pub fusion: RefinedLayerConfig,
}

impl DefeConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> Defe {
        Defe {
            code_full: self.conv.init(device),
            fusion: self.fusion.init(device),
            compress: LinearConfig::new(self.fusion.d_model, self.conv.latent_dim).init(device),
        }
    }
}

/// DEFE minus the pose embedding (shared with the plain frame path). Checkpoint names:
/// `code_full.*`, `encode_compress.0.layers.0.*` (`fusion`), `encode_compress.1` (`compress`).
#[derive(Module, Debug)]
pub struct Defe {
    /// Global motion encoder.
    pub code_full: ConvEncoder,
    /// 2D-wide fusion layer.
    pub fusion: RefinedLayer,
    /// 2D → D compression.
    pub compress: Linear,
}

impl Defe {
    /// Enriches frame embeddings with the global motion token.
    ///
    /// # Shapes
    /// - `x`: `(B, N, F)` padded motion
    /// - `frames`: `(B, N, D)` = `poseEmbedding(x)`
    /// - output: `(B, N, D)`
    pub fn forward(&self, x: Tensor<3>, frames: Tensor<3>) -> Tensor<3> {
        let [b, n, d] = frames.dims();
        let global = self
            .code_full
            .forward(x)
            .reshape([b, 1, d])
            .expand([b, n, d]);
        let h = Tensor::cat(vec![frames, global], 2);
        self.compress
            .forward_rows(self.fusion.forward(h, None, None))
    }
}
