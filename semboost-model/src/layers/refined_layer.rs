//! SemanticBoost's `RefinedLayer`: a llama-style pre-norm transformer layer, optionally with
//! cross-attention to a memory (the SAD layer of paper §3.2, and the 2D-wide fusion layers of
//! DEFE and the ncamd condition compressor):
//!
//! `z += SA(norm1 z)`; `z += CA(norm3 z, W)` (W not normalised); `z += FFN(norm2 z)`.
//! Optional RoPE (`freqs_cis`) on q/k: queries and self-attention keys at positions `0..S`,
//! cross-attention keys at `0..K`.

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Bool, Device, Tensor};

use super::attention::QueryKeyRotary;
use super::rope::{init_rope_table, RopeTable, RotaryPositions};
use super::{
    Attention, AttentionConfig, FeedForward, FeedForwardConfig, FeedForwardKind, Norm, NormConfig,
    NormKind,
};

/// Configuration of a [`RefinedLayer`].
#[derive(Config, Debug)]
pub struct RefinedLayerConfig {
    /// Layer width.
    pub d_model: usize,
    /// Attention heads.
    pub n_heads: usize,
    /// Nominal feed-forward size.
    pub ff_size: usize,
    /// Feed-forward kind.
    pub feed_forward: FeedForwardKind,
    /// Norm kind of norm1/2/3.
    pub norm: NormKind,
    /// Norm epsilon (1e-5 in the reference, also for the 2D-wide layers).
    pub norm_eps: f64,
    /// Whether the layer has a cross-attention block (SAD) or only self-attention.
    pub cross_attention: bool,
    /// Rows of the RoPE table, or `None` for no rotary positions.
    pub rope_rows: Option<usize>,
}

impl RefinedLayerConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> RefinedLayer {
        let attn = AttentionConfig::new(self.d_model, self.n_heads);
        let norm = NormConfig::new(self.d_model, self.norm, self.norm_eps);
        RefinedLayer {
            self_attn: attn.init(device),
            cross_attn: self.cross_attention.then(|| attn.init(device)),
            norm1: norm.init(device),
            norm2: norm.init(device),
            norm3: self.cross_attention.then(|| norm.init(device)),
            ffn: FeedForwardConfig::new(self.d_model, self.ff_size, self.feed_forward).init(device),
            freqs_cis: self
                .rope_rows
                .map(|rows| init_rope_table(rows, self.d_model / self.n_heads, device)),
        }
    }
}

/// Pre-norm layer; field names are the reference checkpoint names.
#[derive(Module, Debug)]
pub struct RefinedLayer {
    /// Self-attention.
    pub self_attn: Attention,
    /// Cross-attention to the word memory (SAD layers only).
    pub cross_attn: Option<Attention>,
    /// Norm before self-attention.
    pub norm1: Norm,
    /// Norm before the feed-forward.
    pub norm2: Norm,
    /// Norm of the query stream before cross-attention.
    pub norm3: Option<Norm>,
    /// Feed-forward.
    pub ffn: FeedForward,
    /// Fixed RoPE angles `(rows, hd/2, 2)` (ncamd).
    pub freqs_cis: Option<RopeTable>,
}

impl RefinedLayer {
    /// Runs the layer: the fused CPU kernels (`crate::fused`) on burn-flex inference tensors,
    /// the tensor ops ([`Self::forward_tensor_ops`]) everywhere else.
    ///
    /// # Shapes
    /// - `z`: `(B, S, D)`
    /// - `memory`: `(B, K, D)`, required iff the layer has cross-attention
    /// - `memory_mask`: optional `(B, K)`, `true` = word excluded (the reference attends to all)
    /// - output: `(B, S, D)`
    pub fn forward(
        &self,
        z: Tensor<3>,
        memory: Option<&Tensor<3>>,
        memory_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        #[cfg(feature = "flex")]
        if let Some(out) =
            crate::fused::refined_layer(self.parts(), &z, memory, memory_mask.as_ref())
        {
            return out;
        }
        self.forward_tensor_ops(z, memory, memory_mask)
    }

    /// The parameters the fused CPU path reads.
    #[cfg(feature = "flex")]
    pub fn parts(&self) -> crate::fused::RefinedParts<'_> {
        crate::fused::RefinedParts {
            self_attn: &self.self_attn,
            cross: self.cross_attn.as_ref().zip(self.norm3.as_ref()),
            norm1: &self.norm1,
            norm2: &self.norm2,
            ffn: &self.ffn,
            freqs_cis: self.freqs_cis.as_ref(),
        }
    }

    /// The layer as burn tensor ops, on any backend (autodiff included).
    ///
    /// # Shapes
    /// Those of [`Self::forward`].
    pub fn forward_tensor_ops(
        &self,
        z: Tensor<3>,
        memory: Option<&Tensor<3>>,
        memory_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let seq_len = z.dims()[1];
        let table = self.freqs_cis.as_ref().map(|t| t.val());
        let seq_pos = table
            .as_ref()
            .map(|t| RotaryPositions::from_table(t, seq_len));
        let self_rot = seq_pos
            .as_ref()
            .map(|p| QueryKeyRotary { query: p, key: p });

        let a = self.norm1.forward(z.clone());
        let z = z + self.self_attn.forward(a.clone(), a, self_rot, None);

        let z = match (&self.cross_attn, &self.norm3, memory) {
            (Some(cross), Some(norm3), Some(mem)) => {
                let word_pos = table
                    .as_ref()
                    .map(|t| RotaryPositions::from_table(t, mem.dims()[1]));
                let cross_rot = seq_pos
                    .as_ref()
                    .zip(word_pos.as_ref())
                    .map(|(q, k)| QueryKeyRotary { query: q, key: k });
                z.clone() + cross.forward(norm3.forward(z), mem.clone(), cross_rot, memory_mask)
            }
            _ => z,
        };
        z.clone() + self.ffn.forward(self.norm2.forward(z))
    }
}
