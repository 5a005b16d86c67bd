//! MDM's post-norm encoder layer ([`crate::mdm::MdmEncoderLayer`], PyTorch `nn.TransformerEncoderLayer`
//! with GELU) in one pass per clip on host slices: packed q/k/v projection, attention on
//! strided views of it, `LN(z + attn)`, `LN(z + W2 gelu(W1 z))`, each residual added by the
//! GEMM that produces it.

use burn::nn::{LayerNorm, Linear};
use burn::tensor::{Bool, Tensor};

use super::attention::attend_heads;
use super::host::{clip, map_clips, mask_values, HostLinear, HostTensor};
use super::kernels::{gelu, layer_norm_in_place};
use super::matmul::Mat;

/// A LayerNorm's scale and shift, borrowed, with its epsilon (MDM's fixed
/// `MDM_LAYER_NORM_EPS`, which every `MdmEncoderLayer` is built with).
struct HostLayerNorm {
    gamma: HostTensor,
    beta: Option<HostTensor>,
    eps: f32,
}

impl HostLayerNorm {
    fn borrow(norm: &LayerNorm, eps: f64) -> Option<Self> {
        Some(Self {
            gamma: HostTensor::borrow(norm.gamma.val())?,
            beta: HostTensor::borrow_optional(norm.beta.as_ref())?,
            eps: eps as f32,
        })
    }

    fn apply(&self, x: &mut [f32]) {
        let beta = self.beta.as_ref().map(|b| b.values());
        layer_norm_in_place(x, self.gamma.values(), beta, self.eps);
    }
}

/// Everything one MDM layer reads, borrowed from its parameters.
struct HostMdmLayer {
    in_proj: HostLinear,
    out_proj: HostLinear,
    heads: usize,
    linear1: HostLinear,
    linear2: HostLinear,
    norm1: HostLayerNorm,
    norm2: HostLayerNorm,
}

/// The parameters of one MDM encoder layer, lent by the layer itself (it dispatches here, so
/// this file names its parts rather than its type, and the two files do not import each other).
pub struct MdmLayerParts<'a> {
    pub in_proj: &'a Linear,
    pub out_proj: &'a Linear,
    pub heads: usize,
    pub linear1: &'a Linear,
    pub linear2: &'a Linear,
    pub norm1: &'a LayerNorm,
    pub norm2: &'a LayerNorm,
    /// The LayerNorms' epsilon (burn keeps the module's own copy private).
    pub eps: f64,
}

impl HostMdmLayer {
    fn borrow(layer: &MdmLayerParts<'_>) -> Option<Self> {
        Some(Self {
            in_proj: HostLinear::borrow(layer.in_proj)?,
            out_proj: HostLinear::borrow(layer.out_proj)?,
            heads: layer.heads,
            linear1: HostLinear::borrow(layer.linear1)?,
            linear2: HostLinear::borrow(layer.linear2)?,
            norm1: HostLayerNorm::borrow(layer.norm1, layer.eps)?,
            norm2: HostLayerNorm::borrow(layer.norm2, layer.eps)?,
        })
    }

    /// One clip: `z` `(S, D)` → `(S, D)`.
    fn forward_clip(&self, z: &[f32], excluded: Option<&[bool]>) -> Vec<f32> {
        let d = self.out_proj.out_features();
        let s = z.len() / d;
        let mut qkv = vec![0.0; s * 3 * d];
        self.in_proj.apply(z, &mut qkv, false);
        let packed = Mat::row_major(&qkv, s, 3 * d);
        let views = (
            packed.columns(0, d),
            packed.columns(d, d),
            packed.columns(2 * d, d),
        );
        let mut heads_out = vec![0.0; s * d];
        attend_heads(views, self.heads, excluded, &mut heads_out);
        let mut out = z.to_vec();
        self.out_proj.apply(&heads_out, &mut out, true);
        self.norm1.apply(&mut out);
        let mut hidden = vec![0.0; s * self.linear1.out_features()];
        self.linear1.apply(&out, &mut hidden, false);
        gelu(&mut hidden);
        self.linear2.apply(&hidden, &mut out, true);
        self.norm2.apply(&mut out);
        out
    }
}

/// [`crate::mdm::MdmEncoderLayer::forward`] on burn-flex inference tensors, or `None` when these tensors
/// are not covered (another backend, autodiff, non-`f32`, mismatched shapes): the caller then
/// runs the tensor-op version.
///
/// # Shapes
/// - `z`: `(B, S, D)`, `key_mask`: `(B, S)` (`true` = excluded)
/// - output: `(B, S, D)`
pub fn mdm_layer(
    layer: MdmLayerParts<'_>,
    z: &Tensor<3>,
    key_mask: Option<&Tensor<2, Bool>>,
) -> Option<Tensor<3>> {
    if !super::applies_to(&z.device()) {
        return None;
    }
    let host = HostMdmLayer::borrow(&layer)?;
    let dims = z.dims();
    let [batch, seq, width] = dims;
    let mask_fits = key_mask.is_none_or(|m| m.dims() == [batch, seq]);
    let heads_fit = host.heads > 0 && width.is_multiple_of(host.heads);
    if width != host.in_proj.in_features() || !mask_fits || !heads_fit {
        return None; // the tensor-op version reports the mismatch
    }
    let mask = key_mask.map(mask_values);
    map_clips(z, |b, z_b| {
        host.forward_clip(z_b, mask.as_deref().map(|m| clip(m, batch, b)))
    })
}
