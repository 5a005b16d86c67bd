//! Position-wise feed-forward of the pre-norm layers: SwiGLU (SemanticBoost, llama style) or a
//! plain two-layer MLP with a chosen activation (ablation).

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::Activation;
use crate::layers::ForwardRows;

/// llama's `multiple_of`: SwiGLU hidden widths are rounded up to a multiple of this.
pub const SWIGLU_MULTIPLE_OF: usize = 256;

/// Which feed-forward a layer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedForwardKind {
    /// `w2(silu(w1 x) * w3 x)`, hidden `256·ceil(int(2ff/3)/256)`, no biases.
    Swiglu,
    /// `w2(act(w1 x))`, hidden `ff`, no biases.
    Mlp(Activation),
}

/// SwiGLU hidden width for a nominal `ff_size`, as SemanticBoost's `FeedForward` computes it.
pub fn swiglu_hidden(ff_size: usize) -> usize {
    let h = 2 * ff_size / 3;
    SWIGLU_MULTIPLE_OF * h.div_ceil(SWIGLU_MULTIPLE_OF)
}

/// Configuration of a [`FeedForward`].
#[derive(Config, Debug)]
pub struct FeedForwardConfig {
    /// Model width.
    pub d_model: usize,
    /// Nominal feed-forward size (`ff_size` of the reference).
    pub ff_size: usize,
    /// SwiGLU or MLP.
    pub kind: FeedForwardKind,
}

impl FeedForwardConfig {
    /// Hidden width actually used.
    pub fn hidden(&self) -> usize {
        match self.kind {
            FeedForwardKind::Swiglu => swiglu_hidden(self.ff_size),
            FeedForwardKind::Mlp(_) => self.ff_size,
        }
    }

    /// Builds the module.
    pub fn init(&self, device: &Device) -> FeedForward {
        let hidden = self.hidden();
        let lin = |i, o| LinearConfig::new(i, o).with_bias(false).init(device);
        match self.kind {
            FeedForwardKind::Swiglu => FeedForward::Swiglu(SwiGlu {
                w1: lin(self.d_model, hidden),
                w2: lin(hidden, self.d_model),
                w3: lin(self.d_model, hidden),
            }),
            FeedForwardKind::Mlp(act) => FeedForward::Mlp(Mlp {
                w1: lin(self.d_model, hidden),
                w2: lin(hidden, self.d_model),
                activation: act,
            }),
        }
    }
}

/// SwiGLU feed-forward. Checkpoint names `w1` (gate), `w2` (down), `w3` (up).
#[derive(Module, Debug)]
pub struct SwiGlu {
    /// Gate projection (SiLU branch).
    pub w1: Linear,
    /// Down projection.
    pub w2: Linear,
    /// Up projection (linear branch).
    pub w3: Linear,
}

/// Two-layer MLP feed-forward. Checkpoint names `w1`, `w2`.
#[derive(Module, Debug)]
pub struct Mlp {
    /// Up projection.
    pub w1: Linear,
    /// Down projection.
    pub w2: Linear,
    /// Hidden activation.
    #[module(skip)]
    pub activation: Activation,
}

/// SwiGLU or MLP.
#[derive(Module, Debug)]
pub enum FeedForward {
    /// SwiGLU.
    Swiglu(SwiGlu),
    /// MLP.
    Mlp(Mlp),
}

impl FeedForward {
    /// Applies the feed-forward.
    ///
    /// # Shapes
    /// - input: `(B, S, D)`
    /// - output: `(B, S, D)`
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        match self {
            FeedForward::Swiglu(f) => {
                let (gate, up) = (f.w1.forward_rows(x.clone()), f.w3.forward_rows(x));
                #[cfg(feature = "flex")]
                let hidden = crate::fused::swiglu_gate(gate, up);
                #[cfg(not(feature = "flex"))]
                let hidden = burn::tensor::activation::silu(gate) * up;
                f.w2.forward_rows(hidden)
            }
            FeedForward::Mlp(f) => {
                f.w2.forward_rows(f.activation.forward(f.w1.forward_rows(x)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swiglu_hidden_matches_reference_rule() {
        // Fixture size ff 128 -> 256; paper size ff 1024 -> 768 (reference README).
        assert_eq!(swiglu_hidden(128), 256);
        assert_eq!(swiglu_hidden(1024), 768);
    }
}
