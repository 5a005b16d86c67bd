//! Fused CPU inference kernels for the transformer layers: CAMD's pre-norm
//! [`RefinedLayer`] (paper §3.2: the SAD decoder layers, DEFE's fusion layer and ncamd's
//! condition compressor) and MDM's post-norm [`MdmEncoderLayer`].
//!
//! Why: on burn-flex a layer is ~25 tensor ops, each its own pass over memory and its own
//! buffer; norms, softmax, activations, the head split/merge copies and the residual adds run
//! single-threaded and took ≈ 40 % of a paper-size CAMD forward next to ≈ 60 % of GEMM. Here a
//! layer is one pass per clip over borrowed weights: GEMMs from the `gemm` crate (the kernels
//! burn-flex itself calls) on strided views — attention reads each head's columns in place —
//! with each residual added by the GEMM that produces it, and one-pass row kernels between
//! them. PyTorch's `nn.TransformerEncoderLayer` has the same kind of inference fast path.
//! Weights are packed once into the micro-kernels' panel layout and cached (`packed.rs`), so
//! no forward repacks them.
//!
//! The fused version is taken only for burn-flex inference tensors (not autodiff, not other
//! backends) and only for the layer kinds it covers; everything else runs the tensor-op
//! version, which stays the reference: `tests/fused_layer.rs` checks the two agree for every
//! feed-forward, rotary and mask combination of `RefinedLayer` (whose LayerNorm variant always
//! runs the tensor ops) and for MDM's layer with and without a frame mask. Set
//! `SEMBOOST_FUSED=0` to turn it off (A/B timing).
//!
//! Training has fused ops of its own on burn-flex's autodiff backend (issue #21): multi-head
//! attention's core (rotary positions, scores, softmax and values on strided head views, no
//! head split or merge copies), attention's softmax, RMSNorm, SwiGLU's gate, the linear layers
//! and DEFE's convs, each one autodiff op with a hand-written backward instead of burn's composition of 3–20 ops
//! (`flex_autodiff.rs` says why).
//!
//! [`RefinedLayer`]: crate::layers::RefinedLayer
//! [`MdmEncoderLayer`]: crate::mdm::MdmEncoderLayer

mod attention;
mod attention_autodiff;
mod conv1d_autodiff;
mod flex_autodiff;
mod host;
mod kernels;
mod layer;
mod linear_autodiff;
mod matmul;
mod mdm_layer;
mod packed;
mod rms_norm_autodiff;
mod softmax_autodiff;
mod swiglu_autodiff;

use std::sync::OnceLock;

use burn::tensor::Device;

use crate::backend::is_cpu_inference;

pub use attention_autodiff::{multi_head_attention, RotaryAngles};
pub use conv1d_autodiff::conv1d;
pub use flex_autodiff::is_flex_autodiff;
pub use layer::{refined_layer, RefinedParts};
pub use linear_autodiff::linear;
pub use mdm_layer::{mdm_layer, MdmLayerParts};
pub use rms_norm_autodiff::rms_norm;
pub use softmax_autodiff::masked_softmax;
pub use swiglu_autodiff::swiglu_gate;

/// Environment switch: `SEMBOOST_FUSED=0` runs the tensor-op layers everywhere.
pub const FUSED_ENV: &str = "SEMBOOST_FUSED";

/// Whether fused kernels are on for this process (read once from [`FUSED_ENV`]).
pub fn enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| std::env::var(FUSED_ENV).map_or(true, |v| v.trim() != "0"))
}

/// Whether tensors on `device` take the fused path: CPU inference
/// ([`is_cpu_inference`]) on burn-flex, switch on.
pub fn applies_to(device: &Device) -> bool {
    enabled() && is_cpu_inference(device) && *device == Device::flex()
}
