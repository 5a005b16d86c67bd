//! A linear layer `y = x·W + b` over rows as one autodiff op on burn-flex, for training
//! (issue #21).
//!
//! burn runs it as a matmul and a broadcast bias add, and walks both back. On burn-flex every
//! matmul output is allocated zeroed at byte alignment and then copied into an aligned buffer
//! (`FlexTensor::empty`), the backward's products are separate ops with buffers of their own,
//! and the bias gradient is a reduction op of its own: together ≈ 5 % of a training step next
//! to the products themselves. Here the forward is one GEMM into a buffer that already holds the
//! bias, and the backward two GEMMs on strided views of the saved input and weight,
//! `dx = g·Wᵀ` and `dW = xᵀ·g`, and one column sum, `db = Σ_rows g`. The weight layout is
//! `burn::nn::Linear`'s `(d_in, d_out)`.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use burn::nn::Linear;
use burn::tensor::Tensor;
use burn_flex::{Flex, FlexTensor};

use super::flex_autodiff::{
    dims_of, finish_keeping_input_and_weight, flex_tensor, is_flex_autodiff, primitive, row_major,
    FlexAutodiff,
};
use super::matmul::{matmul, Mat, Strides};

/// `linear.forward(x)` for a matrix of rows: the one-op version on `f32` burn-flex autodiff
/// tensors, burn's module anywhere else.
///
/// # Shapes
/// - `x`: `(rows, d_in)`
/// - output: `(rows, d_out)`
pub fn linear(linear: &Linear, x: Tensor<2>) -> Tensor<2> {
    let weight = linear.weight.val();
    let bias = linear.bias.as_ref().map(|b| b.val());
    let applies = x.dims()[1] == weight.dims()[0]
        && is_flex_autodiff(&x)
        && is_flex_autodiff(&weight)
        && bias.as_ref().is_none_or(is_flex_autodiff);
    if !applies {
        return linear.forward(x);
    }
    match bias {
        Some(bias) => record([primitive(x), primitive(weight), primitive(bias)]),
        None => record([primitive(x), primitive(weight)]),
    }
}

/// Runs the forward of `[x, weight]` or `[x, weight, bias]` and records it on the graph.
fn record<const N: usize>(parents: [FloatTensor<FlexAutodiff>; N]) -> Tensor<2> {
    let prep = LinearBackward::<N>
        .prepare::<NoCheckpointing>(parents.each_ref().map(|p| p.node()))
        .compute_bound()
        .stateful();
    let bias = parents.get(2).map(|b| b.primitive());
    let output = forward(parents[0].primitive(), parents[1].primitive(), bias);
    finish_keeping_input_and_weight(prep, parents, output)
}

/// `x·W + b`: the bias is written into every row first and the product added to it.
fn forward(x: &FlexTensor, weight: &FlexTensor, bias: Option<&FlexTensor>) -> FlexTensor {
    let (x, weight) = (x.to_contiguous(), weight.to_contiguous());
    let [rows, d_in] = matrix_dims(&x);
    let d_out = matrix_dims(&weight)[1];
    let mut out = match bias {
        Some(bias) => row_major(&bias.to_contiguous()).repeat(rows),
        None => vec![0.0; rows * d_out],
    };
    matmul(
        &mut out,
        Strides::row_major(rows, d_out),
        Mat::row_major(row_major(&x), rows, d_in),
        Mat::row_major(row_major(&weight), d_in, d_out),
        1.0,
        bias.is_some(),
    );
    flex_tensor(out, vec![rows, d_out])
}

/// The two dimensions of a matrix.
fn matrix_dims(x: &FlexTensor) -> [usize; 2] {
    let dims = dims_of(x);
    [dims[0], dims[1]]
}

/// The backward of [`linear`] with `N − 2` biases (0 or 1), from its saved input and weight.
#[derive(Debug)]
struct LinearBackward<const N: usize>;

impl<const N: usize> Backward<Flex, N> for LinearBackward<N> {
    /// The forward's `x` and weight.
    type State = (FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, N>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<Flex>(&ops.node).to_contiguous();
        let (x, weight) = (ops.state.0.to_contiguous(), ops.state.1.to_contiguous());
        let [rows, d_in] = matrix_dims(&x);
        let d_out = matrix_dims(&weight)[1];
        let g = Mat::row_major(row_major(&grad), rows, d_out);
        let [x_node, weight_node, ..] = &ops.parents[..] else {
            unreachable!("a linear op has the input and the weight as parents")
        };
        if let Some(node) = x_node {
            let mut dx = vec![0.0; rows * d_in];
            let w_t = Mat::row_major(row_major(&weight), d_in, d_out).transposed();
            matmul(&mut dx, Strides::row_major(rows, d_in), g, w_t, 1.0, false);
            grads.register::<Flex>(node.id, flex_tensor(dx, vec![rows, d_in]));
        }
        if let Some(node) = weight_node {
            let mut dw = vec![0.0; d_in * d_out];
            let x_t = Mat::row_major(row_major(&x), rows, d_in).transposed();
            matmul(&mut dw, Strides::row_major(d_in, d_out), x_t, g, 1.0, false);
            grads.register::<Flex>(node.id, flex_tensor(dw, vec![d_in, d_out]));
        }
        if let Some(Some(node)) = ops.parents.get(2) {
            let mut db = vec![0.0f32; d_out];
            for row in row_major(&grad).chunks_exact(d_out) {
                db.iter_mut().zip(row).for_each(|(s, v)| *s += v);
            }
            grads.register::<Flex>(node.id, flex_tensor(db, vec![d_out]));
        }
    }
}
