//! How the time embedding joins the text tokens (paper §3.2; `txt_tokens` in SemanticBoost):
//! `add` (camd: `k = c + e_t` on every row) or `layer` (ncamd: `k = condition_compress.1(
//! RefinedLayer_2D(cat[e_t repeated, c]))`, a self-attention over the text rows).

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::layers::ForwardRows;
use crate::layers::{RefinedLayer, RefinedLayerConfig};

/// Time/text fusion choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeTextFusion {
    /// `k = c + e_t` (`txt_tokens = 1`).
    Add,
    /// 2D-wide fusion layer + compression (`txt_tokens = 2`).
    Layer,
}

/// Configuration of a [`ConditionCompressor`].
#[derive(Config, Debug)]
pub struct ConditionCompressorConfig {
    /// The 2D-wide layer (no cross-attention, no RoPE).
    pub fusion: RefinedLayerConfig,
    /// Latent width D.
    pub latent_dim: usize,
}

impl ConditionCompressorConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> ConditionCompressor {
        ConditionCompressor {
            fusion: self.fusion.init(device),
            compress: LinearConfig::new(self.fusion.d_model, self.latent_dim).init(device),
        }
    }
}

/// ncamd's condition compressor. Checkpoint names `condition_compress.0.layers.0.*` (`fusion`)
/// and `condition_compress.1` (`compress`).
#[derive(Module, Debug)]
pub struct ConditionCompressor {
    /// 2D-wide fusion layer.
    pub fusion: RefinedLayer,
    /// 2D → D.
    pub compress: Linear,
}

impl ConditionCompressor {
    /// Fuses time into the text rows.
    ///
    /// # Shapes
    /// - `text`: `(B, R, D)` embedded (possibly zeroed) text rows
    /// - `time`: `(B, D)`
    /// - output: `(B, R, D)`
    pub fn forward(&self, text: Tensor<3>, time: Tensor<2>) -> Tensor<3> {
        let [b, r, d] = text.dims();
        let time = time.reshape([b, 1, d]).expand([b, r, d]);
        let h = Tensor::cat(vec![time, text], 2);
        self.compress
            .forward_rows(self.fusion.forward(h, None, None))
    }
}
