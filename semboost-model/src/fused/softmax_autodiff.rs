//! Attention's softmax as one autodiff op on burn-flex, for training (issue #21).
//!
//! Why: on `Autodiff<Flex>`, `burn::tensor::module::attention` is burn's composed fallback, so a
//! training step records ten autodiff ops on every `(B, H, Sq, Sk)` score tensor (scale, mask,
//! max, clamp, shift, exp, sum, clamp, divide) and its backward walks them all again: ≈ 20 passes
//! over the scores, a second `exp` (burn's exp backward recomputes its forward, one scalar `expf`
//! per element) and an index scatter for the max. Here the forward is one pass per row (scale,
//! key mask, the fused kernels' vectorised exp) and the backward reuses the saved probabilities
//! `y`: `dx = scale · y ⊙ (g − Σ_k g ⊙ y)`, the softmax Jacobian-vector product, one pass.
//!
//! A row whose keys are all masked gives zeros and a zero gradient, as burn's fallback does.
//! The op is taken only for `f32` tensors of burn-flex's autodiff backend; every other backend
//! keeps burn's own attention. `tests/fused_layer.rs` checks values and gradients against it.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::tensor::{Bool, Tensor};
use burn_flex::{Flex, FlexTensor};

use super::flex_autodiff::{
    contiguous_values, dims_of, flex_tensor, is_flex_autodiff, row_major, FlexAutodiff,
};
use super::host::mask_values;
use super::kernels::{softmax_backward_rows, softmax_rows};

/// `softmax(scale · scores)` over the last axis, keys where `key_mask` is `true` excluded. On
/// `f32` burn-flex autodiff tensors this is the one-op version; anywhere else (or for a mask
/// that is not `(B, Sk)`) the same function from burn's tensor ops.
///
/// # Shapes
/// - `scores`: `(B, H, Sq, Sk)`
/// - `key_mask`: optional `(B, Sk)`, `true` = key excluded
/// - output: `(B, H, Sq, Sk)`
pub fn masked_softmax(
    scores: Tensor<4>,
    scale: f32,
    key_mask: Option<Tensor<2, Bool>>,
) -> Tensor<4> {
    let [batch, _, _, keys] = scores.dims();
    // Only masks of shape (B, Sk) are read, and only for the one-op version: anything else
    // goes to burn's ops without a read-back.
    let readable = key_mask.as_ref().is_none_or(|m| m.dims() == [batch, keys]);
    if !readable || !is_flex_autodiff(&scores) {
        return composed_softmax(scores, scale, key_mask);
    }
    let excluded = key_mask.as_ref().map(mask_values);
    let scores = scores
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked by is_flex_autodiff");
    Tensor::from_primitive::<FlexAutodiff>(softmax_op(scores, scale, excluded))
}

/// [`masked_softmax`] from burn's tensor ops, as `burn::tensor::module::attention`'s fallback
/// computes it: a fully masked row gives zeros, not NaN.
fn composed_softmax(scores: Tensor<4>, scale: f32, key_mask: Option<Tensor<2, Bool>>) -> Tensor<4> {
    let [batch, heads, queries, keys] = scores.dims();
    let scores = scores.mul_scalar(scale);
    let scores = match key_mask {
        Some(mask) => scores.mask_fill(
            mask.reshape([batch, 1, 1, keys])
                .expand([batch, heads, queries, keys]),
            f32::NEG_INFINITY,
        ),
        None => scores,
    };
    let max = scores.clone().detach().max_dim(3).clamp_min(f32::MIN);
    let exp = (scores - max).exp();
    let sum = exp.clone().sum_dim(3).clamp_min(f32::MIN_POSITIVE);
    exp / sum
}

/// Records the softmax with its saved-output backward (or just computes it when untracked).
fn softmax_op(
    scores: FloatTensor<FlexAutodiff>,
    scale: f32,
    excluded: Option<Vec<bool>>,
) -> FloatTensor<FlexAutodiff> {
    let prep = SoftmaxBackward { scale }
        .prepare::<NoCheckpointing>([scores.node()])
        .compute_bound()
        .stateful();
    let probabilities = forward(scores.primitive(), scale, excluded.as_deref());
    match prep {
        OpsKind::Tracked(prep) => prep.finish(probabilities.clone(), probabilities),
        OpsKind::UnTracked(prep) => prep.finish(probabilities),
    }
}

/// `softmax(scale · x)` row by row; the rows of clip `b` exclude the keys flagged in row `b`
/// of `excluded`.
///
/// # Shapes
/// - `x`: `(B, H, Sq, Sk)`, `excluded`: `(B, Sk)` row-major
/// - output: `(B, H, Sq, Sk)` contiguous
fn forward(x: &FlexTensor, scale: f32, excluded: Option<&[bool]>) -> FlexTensor {
    let dims = dims_of(x);
    let keys = dims[3];
    let mut values = contiguous_values(x);
    if keys > 0 {
        values.iter_mut().for_each(|v| *v *= scale);
        let per_clip = values.len() / dims[0].max(1);
        for (b, clip) in values.chunks_mut(per_clip.max(1)).enumerate() {
            let mask = excluded.map(|m| &m[b * keys..(b + 1) * keys]);
            softmax_rows(clip, keys, mask);
        }
    }
    flex_tensor(values, dims)
}

/// The backward of [`forward`]: the softmax Jacobian-vector product from the saved output.
#[derive(Debug)]
struct SoftmaxBackward {
    scale: f32,
}

impl Backward<Flex, 1> for SoftmaxBackward {
    /// The forward's probabilities.
    type State = FlexTensor;

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [parent] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        if let Some(parent) = parent {
            let input_grad = softmax_grad(&ops.state, &grad, self.scale);
            grads.register::<Flex>(parent.id, input_grad);
        }
    }
}

/// `scale · y ⊙ (g − Σ_k g ⊙ y)` for every row of the last axis.
///
/// # Shapes
/// - `probabilities` (`y`), `grad` (`g`), output: `(…, Sk)`
fn softmax_grad(probabilities: &FlexTensor, grad: &FlexTensor, scale: f32) -> FlexTensor {
    let dims = dims_of(probabilities);
    let keys = *dims.last().expect("softmax output has a last axis");
    let probabilities = probabilities.to_contiguous();
    let mut g = contiguous_values(grad);
    softmax_backward_rows(&mut g, row_major(&probabilities), keys, scale);
    flex_tensor(g, dims)
}
