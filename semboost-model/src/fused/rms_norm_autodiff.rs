//! RMSNorm as one autodiff op on burn-flex, for training (issue #21).
//!
//! CAMD's layers normalise with RMSNorm (`y = x · r · γ`, `r = 1/sqrt(mean(x²) + eps)` per row,
//! as `burn::nn::RmsNorm` and SemanticBoost's `RMSNorm`). burn composes it from six ops (square,
//! mean, add, sqrt, divide, scale) and walks them all back. Here the forward is one pass per row
//! and keeps `r`; the backward is one pass from the saved input, with `u = g ⊙ γ`:
//! `dx = r·u − x · r³ · mean(u ⊙ x)`, `dγ = Σ_rows g ⊙ x · r`.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::nn::RmsNorm;
use burn::tensor::Tensor;
use burn_flex::{Flex, FlexTensor};

use super::flex_autodiff::{
    contiguous_values, dims_of, flex_tensor, is_flex_autodiff, row_major, FlexAutodiff,
};
use super::kernels::rms;

/// `norm.forward(x)`: the one-op version on `f32` burn-flex autodiff tensors, burn's module
/// anywhere else.
///
/// # Shapes
/// - `x`, output: `(…, d)` with `d` the norm's width
pub fn rms_norm<const D: usize>(norm: &RmsNorm, x: Tensor<D>) -> Tensor<D> {
    let gamma = norm.gamma.val();
    let width = gamma.dims()[0];
    if x.dims()[D - 1] != width || !is_flex_autodiff(&x) || !is_flex_autodiff(&gamma) {
        return norm.forward(x);
    }
    let x = x
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked above");
    let gamma = gamma
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked above");
    let prep = RmsNormBackward
        .prepare::<NoCheckpointing>([x.node(), gamma.node()])
        .compute_bound()
        .stateful();
    let (output, inv_rms) = forward(x.primitive(), gamma.primitive(), norm.epsilon as f32);
    let output = match prep {
        OpsKind::Tracked(prep) => {
            let state = (x.into_primitive(), gamma.into_primitive(), inv_rms);
            prep.finish(state, output)
        }
        OpsKind::UnTracked(prep) => prep.finish(output),
    };
    Tensor::from_primitive::<FlexAutodiff>(output)
}

/// `x · r · γ` row by row, and the rows' `r`.
fn forward(x: &FlexTensor, gamma: &FlexTensor, eps: f32) -> (FlexTensor, Vec<f32>) {
    let gamma = contiguous_values(gamma);
    let mut y = contiguous_values(x);
    let inv_rms: Vec<f32> = y
        .chunks_exact_mut(gamma.len())
        .map(|row| {
            let r = 1.0 / rms(row, eps);
            row.iter_mut().zip(&gamma).for_each(|(v, g)| *v *= r * g);
            r
        })
        .collect();
    (flex_tensor(y, dims_of(x)), inv_rms)
}

/// The backward of [`rms_norm`], from its saved input, `γ` and the rows' `r`.
#[derive(Debug)]
struct RmsNormBackward;

impl Backward<Flex, 2> for RmsNormBackward {
    /// The forward's `x`, `γ` and `r` per row.
    type State = (FlexTensor, FlexTensor, Vec<f32>);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [x_node, gamma_node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (x, gamma, inv_rms) = ops.state;
        let dims = dims_of(&x);
        let x = x.to_contiguous();
        let x = row_major(&x);
        let gamma = contiguous_values(&gamma);
        let mut g = contiguous_values(&grad);
        let d = gamma.len();
        let mut d_gamma = vec![0.0f32; d];
        for ((g_row, x_row), &r) in g.chunks_exact_mut(d).zip(x.chunks_exact(d)).zip(&inv_rms) {
            let mut u_dot_x = 0.0f32;
            for ((dg, &gv), (&xv, &gm)) in d_gamma
                .iter_mut()
                .zip(g_row.iter())
                .zip(x_row.iter().zip(&gamma))
            {
                *dg += gv * xv * r;
                u_dot_x += gv * gm * xv;
            }
            let correction = r * r * r * u_dot_x / d as f32;
            for ((gv, &xv), &gm) in g_row.iter_mut().zip(x_row).zip(&gamma) {
                *gv = r * *gv * gm - xv * correction;
            }
        }
        if let Some(node) = x_node {
            grads.register::<Flex>(node.id, flex_tensor(g, dims));
        }
        if let Some(node) = gamma_node {
            grads.register::<Flex>(node.id, flex_tensor(d_gamma, vec![d]));
        }
    }
}
