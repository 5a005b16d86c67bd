//! Multi-head self-attention with an additive mask, shared by the BERT (MiniLM), CLIP and
//! learned text transformers (Vaswani et al. 2017, §3.2.2).
//!
//! The four projections keep PyTorch's separate query/key/value/output layout so checkpoint
//! tensors map onto them one-to-one (`attention.self.query` in BERT, `self_attn.q_proj` in CLIP).

use crate::layers::ForwardRows;
use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::softmax;
use burn::tensor::{Bool, Device, Tensor};

/// Score added where attention is forbidden. Finite so a row with every key masked (padding
/// queries, which nobody reads) still gives a defined softmax instead of NaN.
pub const MASKED_SCORE: f32 = -1.0e9;

/// Configuration of [`SelfAttention`].
#[derive(Config, Debug)]
pub struct SelfAttentionConfig {
    /// Model width D.
    pub d_model: usize,
    /// Heads; must divide D.
    pub n_heads: usize,
}

impl SelfAttentionConfig {
    /// Random initialisation (burn's default for `Linear`).
    pub fn init(&self, device: &Device) -> SelfAttention {
        let linear = || LinearConfig::new(self.d_model, self.d_model).init(device);
        SelfAttention {
            query: linear(),
            key: linear(),
            value: linear(),
            output: linear(),
            n_heads: self.n_heads,
        }
    }
}

/// Scaled dot-product self-attention over `n_heads` heads.
#[derive(Module, Debug)]
pub struct SelfAttention {
    /// Query projection.
    pub query: Linear,
    /// Key projection.
    pub key: Linear,
    /// Value projection.
    pub value: Linear,
    /// Output projection.
    pub output: Linear,
    /// Number of heads.
    pub n_heads: usize,
}

impl SelfAttention {
    /// Attends every position to every allowed position.
    ///
    /// # Shapes
    /// - `x`: `(B, K, D)`
    /// - `bias`: `(B or 1, 1, K or 1, K)` additive score bias (0 where allowed,
    ///   [`MASKED_SCORE`] where not), broadcast over heads
    /// - output: `(B, K, D)`
    pub fn forward(&self, x: Tensor<3>, bias: Tensor<4>) -> Tensor<3> {
        let [batch, len, width] = x.dims();
        let head_dim = width / self.n_heads;
        let split = |t: Tensor<3>| {
            t.reshape([batch, len, self.n_heads, head_dim])
                .swap_dims(1, 2)
        };
        let q = split(self.query.forward_rows(x.clone()));
        let k = split(self.key.forward_rows(x.clone()));
        let v = split(self.value.forward_rows(x));
        let scores = q
            .matmul(k.swap_dims(2, 3))
            .div_scalar((head_dim as f64).sqrt())
            + bias;
        let context = probabilities(scores).matmul(v);
        self.output
            .forward_rows(context.swap_dims(1, 2).reshape([batch, len, width]))
    }
}

/// `softmax(scores)` over the keys: for training on the CPU the one-op softmax whose backward
/// reuses its output (`crate::fused`), burn's otherwise.
fn probabilities(scores: Tensor<4>) -> Tensor<4> {
    #[cfg(feature = "flex")]
    if crate::fused::is_flex_autodiff(&scores) {
        return crate::fused::masked_softmax(scores, 1.0, None);
    }
    softmax(scores, 3)
}

/// Additive bias that hides padding keys.
///
/// # Shapes
/// - `mask`: `(B, K)`, `true` at real tokens
/// - output: `(B, 1, 1, K)`
pub fn padding_bias(mask: Tensor<2, Bool>) -> Tensor<4> {
    let [batch, len] = mask.dims();
    let zeros = Tensor::<2>::zeros([batch, len], &mask.device());
    zeros
        .mask_fill(mask.bool_not(), MASKED_SCORE)
        .reshape([batch, 1, 1, len])
}

/// Additive bias that lets position i see only positions ≤ i (CLIP's causal mask).
///
/// # Shapes
/// - output: `(1, 1, K, K)`
pub fn causal_bias(len: usize, device: &Device) -> Tensor<4> {
    // burn's `tril_mask` is `true` *outside* the lower triangle: exactly the future keys.
    let future = Tensor::<2, Bool>::tril_mask([len, len], 0, device);
    Tensor::<2>::zeros([len, len], device)
        .mask_fill(future, MASKED_SCORE)
        .reshape([1, 1, len, len])
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Distribution, TensorData};

    #[test]
    fn padding_keys_do_not_change_real_outputs() {
        let device = crate::test_device();
        let attention = SelfAttentionConfig::new(8, 2).init(&device);
        let x = Tensor::<3>::random([1, 4, 8], Distribution::Normal(0.0, 1.0), &device);
        let mask = Tensor::<2, Bool>::from_data(
            TensorData::new(vec![true, true, false, false], [1, 4]),
            &device,
        );
        let full = attention.forward(x.clone(), padding_bias(mask));
        let short = attention.forward(
            x.slice([0..1, 0..2, 0..8]),
            padding_bias(Tensor::from_data(
                TensorData::new(vec![true, true], [1, 2]),
                &device,
            )),
        );
        full.slice([0..1, 0..2, 0..8])
            .into_data()
            .assert_approx_eq::<f32>(&short.into_data(), Default::default());
    }

    #[test]
    fn causal_bias_hides_the_future() {
        let bias = causal_bias(3, &crate::test_device())
            .into_data()
            .try_into_vec::<f32>()
            .unwrap();
        assert_eq!(bias[..3], [0.0, MASKED_SCORE, MASKED_SCORE]);
        assert_eq!(bias[6..], [0.0, 0.0, 0.0]);
    }
}
