//! One `torch.nn.TransformerEncoderLayer` as MDM uses it (post-norm, exact GELU, packed q/k/v
//! projection with biases): `z = LN1(z + MHA(z))`, `z = LN2(z + linear2(gelu(linear1 z)))`.

use burn::config::Config;
use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::tensor::{activation, Bool, Device, Tensor};

use crate::layers::attention::{merge_heads, scaled_dot_product, split_heads};
use crate::layers::ForwardRows;

/// PyTorch's `layer_norm_eps` default, used by MDM.
pub const MDM_LAYER_NORM_EPS: f64 = 1e-5;

/// Configuration of an [`MdmEncoderLayer`].
#[derive(Config, Debug)]
pub struct MdmEncoderLayerConfig {
    /// Latent width D.
    pub d_model: usize,
    /// Heads.
    pub n_heads: usize,
    /// Feed-forward width.
    pub ff_size: usize,
}

impl MdmEncoderLayerConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> MdmEncoderLayer {
        let d = self.d_model;
        let norm = || {
            LayerNormConfig::new(d)
                .with_epsilon(MDM_LAYER_NORM_EPS)
                .init(device)
        };
        MdmEncoderLayer {
            self_attn: PackedSelfAttention {
                in_proj: LinearConfig::new(d, 3 * d).init(device),
                out_proj: LinearConfig::new(d, d).init(device),
                n_heads: self.n_heads,
            },
            linear1: LinearConfig::new(d, self.ff_size).init(device),
            linear2: LinearConfig::new(self.ff_size, d).init(device),
            norm1: norm(),
            norm2: norm(),
        }
    }
}

/// `nn.MultiheadAttention` with the packed `in_proj_weight` (rows q | k | v) and biases.
/// Checkpoint names `self_attn.in_proj_weight`, `self_attn.in_proj_bias`, `self_attn.out_proj.*`.
#[derive(Module, Debug)]
pub struct PackedSelfAttention {
    /// Packed q/k/v projection D → 3D.
    pub in_proj: Linear,
    /// Output projection.
    pub out_proj: Linear,
    /// Heads.
    pub n_heads: usize,
}

impl PackedSelfAttention {
    /// Self-attention with an optional key padding mask.
    ///
    /// # Shapes
    /// - `z`: `(B, S, D)`, `key_mask`: `(B, S)` with `true` = excluded key
    /// - output: `(B, S, D)`
    pub fn forward(&self, z: Tensor<3>, key_mask: Option<Tensor<2, Bool>>) -> Tensor<3> {
        let d = z.dims()[2];
        let qkv = self.in_proj.forward_rows(z);
        let q = split_heads(qkv.clone().narrow(2, 0, d), self.n_heads);
        let k = split_heads(qkv.clone().narrow(2, d, d), self.n_heads);
        let v = split_heads(qkv.narrow(2, 2 * d, d), self.n_heads);
        self.out_proj
            .forward_rows(merge_heads(scaled_dot_product(q, k, v, key_mask)))
    }
}

/// Post-norm encoder layer; field names are the checkpoint names.
#[derive(Module, Debug)]
pub struct MdmEncoderLayer {
    /// Attention.
    pub self_attn: PackedSelfAttention,
    /// Feed-forward up.
    pub linear1: Linear,
    /// Feed-forward down.
    pub linear2: Linear,
    /// LayerNorm after the attention residual.
    pub norm1: LayerNorm,
    /// LayerNorm after the feed-forward residual.
    pub norm2: LayerNorm,
}

impl MdmEncoderLayer {
    /// Runs the layer: the fused CPU kernels (`crate::fused`) on burn-flex inference tensors,
    /// the tensor ops ([`Self::forward_tensor_ops`]) everywhere else.
    ///
    /// # Shapes
    /// - `z`: `(B, S, D)`, `key_mask`: optional `(B, S)`, `true` = padded key
    /// - output: `(B, S, D)`
    pub fn forward(&self, z: Tensor<3>, key_mask: Option<Tensor<2, Bool>>) -> Tensor<3> {
        #[cfg(feature = "flex")]
        if let Some(out) = crate::fused::mdm_layer(self.parts(), &z, key_mask.as_ref()) {
            return out;
        }
        self.forward_tensor_ops(z, key_mask)
    }

    /// The parameters the fused CPU path reads.
    #[cfg(feature = "flex")]
    pub fn parts(&self) -> crate::fused::MdmLayerParts<'_> {
        crate::fused::MdmLayerParts {
            in_proj: &self.self_attn.in_proj,
            out_proj: &self.self_attn.out_proj,
            heads: self.self_attn.n_heads,
            linear1: &self.linear1,
            linear2: &self.linear2,
            norm1: &self.norm1,
            norm2: &self.norm2,
            eps: MDM_LAYER_NORM_EPS,
        }
    }

    /// The layer as burn tensor ops, on any backend (autodiff included).
    ///
    /// # Shapes
    /// Those of [`Self::forward`].
    pub fn forward_tensor_ops(&self, z: Tensor<3>, key_mask: Option<Tensor<2, Bool>>) -> Tensor<3> {
        let z = self
            .norm1
            .forward(z.clone() + self.self_attn.forward(z, key_mask));
        let ff = self
            .linear2
            .forward_rows(activation::gelu(self.linear1.forward_rows(z.clone())));
        self.norm2.forward(z + ff)
    }
}
