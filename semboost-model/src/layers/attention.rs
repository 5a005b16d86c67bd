//! Multi-head attention with separate `wq/wk/wv/wo` projections, as in SemanticBoost's
//! `RefinedLayer` (self- and cross-attention), optionally with rotary positions on q and k.

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::module::attention;
use burn::tensor::ops::AttentionModuleOptions;
use burn::tensor::{Bool, Device, Tensor};

use super::rope::RotaryPositions;
use crate::layers::ForwardRows;

/// Configuration of an [`Attention`].
#[derive(Config, Debug)]
pub struct AttentionConfig {
    /// Model width D (queries, keys and values all have this width).
    pub d_model: usize,
    /// Number of heads H; the head width is D/H.
    pub n_heads: usize,
    /// Whether the four projections have biases (SemanticBoost: none).
    #[config(default = false)]
    pub bias: bool,
}

impl AttentionConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> Attention {
        let lin = || {
            LinearConfig::new(self.d_model, self.d_model)
                .with_bias(self.bias)
                .init(device)
        };
        Attention {
            wq: lin(),
            wk: lin(),
            wv: lin(),
            wo: lin(),
            n_heads: self.n_heads,
        }
    }
}

/// Scaled dot-product attention over all keys, scale `1/sqrt(D/H)`.
#[derive(Module, Debug)]
pub struct Attention {
    /// Query projection.
    pub wq: Linear,
    /// Key projection.
    pub wk: Linear,
    /// Value projection.
    pub wv: Linear,
    /// Output projection.
    pub wo: Linear,
    /// Number of heads.
    pub n_heads: usize,
}

/// Rotary positions for the queries and for the keys of one attention call.
#[derive(Clone, Copy, Debug)]
pub struct QueryKeyRotary<'a> {
    /// Positions of the query rows.
    pub query: &'a RotaryPositions,
    /// Positions of the key rows.
    pub key: &'a RotaryPositions,
}

impl Attention {
    /// Attends from `queries` to `memory` (pass the same tensor for self-attention).
    ///
    /// # Shapes
    /// - `queries`: `(B, Sq, D)` (already normalised by the caller)
    /// - `memory`: `(B, Sk, D)`
    /// - `key_mask`: optional `(B, Sk)`, `true` = key is excluded
    /// - output: `(B, Sq, D)`
    pub fn forward(
        &self,
        queries: Tensor<3>,
        memory: Tensor<3>,
        rotary: Option<QueryKeyRotary<'_>>,
        key_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let q = self.wq.forward_rows(queries);
        let k = self.wk.forward_rows(memory.clone());
        let v = self.wv.forward_rows(memory);
        #[cfg(feature = "flex")]
        if let Some(out) = self.fused_training_core((&q, &k, &v), rotary, key_mask.as_ref()) {
            return self.wo.forward_rows(out);
        }
        let (q, k, v) = (
            split_heads(q, self.n_heads),
            split_heads(k, self.n_heads),
            split_heads(v, self.n_heads),
        );
        let (q, k) = match rotary {
            Some(rot) => (rot.query.rotate(q), rot.key.rotate(k)),
            None => (q, k),
        };
        let out = scaled_dot_product(q, k, v, key_mask);
        self.wo.forward_rows(merge_heads(out))
    }

    /// Training on the CPU (burn-flex autodiff): rotary positions, scores, softmax and values as
    /// one op on strided head views (`fused/attention_autodiff.rs`); `None` elsewhere.
    ///
    /// # Shapes
    /// - `q`: `(B, Sq, D)`, `k`, `v`: `(B, Sk, D)` (projected); output: `(B, Sq, D)`
    #[cfg(feature = "flex")]
    fn fused_training_core(
        &self,
        qkv: (&Tensor<3>, &Tensor<3>, &Tensor<3>),
        rotary: Option<QueryKeyRotary<'_>>,
        key_mask: Option<&Tensor<2, Bool>>,
    ) -> Option<Tensor<3>> {
        if !crate::fused::is_flex_autodiff(qkv.0) {
            return None;
        }
        let angles = match rotary {
            Some(rot) => Some(crate::fused::RotaryAngles {
                query: rot.query.angles()?,
                key: rot.key.angles()?,
            }),
            None => None,
        };
        crate::fused::multi_head_attention(qkv, self.n_heads, angles, key_mask)
    }
}

/// `(B, S, D)` → `(B, H, S, D/H)`.
pub fn split_heads(x: Tensor<3>, n_heads: usize) -> Tensor<4> {
    let [b, s, d] = x.dims();
    x.reshape([b, s, n_heads, d / n_heads]).swap_dims(1, 2)
}

/// `(B, H, S, hd)` → `(B, S, H·hd)`.
pub fn merge_heads(x: Tensor<4>) -> Tensor<3> {
    let [b, h, s, hd] = x.dims();
    x.swap_dims(1, 2).reshape([b, s, h * hd])
}

/// `softmax(q kᵀ / sqrt(hd)) v` with an optional key padding mask (`true` = excluded).
///
/// # Shapes
/// - `q`: `(B, H, Sq, hd)`, `k`/`v`: `(B, H, Sk, hd)`, `key_mask`: `(B, Sk)`
/// - output: `(B, H, Sq, hd)`
pub fn scaled_dot_product(
    q: Tensor<4>,
    k: Tensor<4>,
    v: Tensor<4>,
    key_mask: Option<Tensor<2, Bool>>,
) -> Tensor<4> {
    #[cfg(feature = "flex")]
    if crate::fused::is_flex_autodiff(&q) {
        // Training on the CPU: one softmax op whose backward reuses its output (fused/).
        let scale = 1.0 / (q.dims()[3] as f32).sqrt();
        let scores = q.matmul(k.swap_dims(2, 3));
        return crate::fused::masked_softmax(scores, scale, key_mask).matmul(v);
    }
    let [b, h, sq, _] = q.dims();
    let sk = k.dims()[2];
    let mask = key_mask.map(|m| m.reshape([b, 1, 1, sk]).expand([b, h, sq, sk]));
    attention(q, k, v, mask, None, AttentionModuleOptions::default())
}
