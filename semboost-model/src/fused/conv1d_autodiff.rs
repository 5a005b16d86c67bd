//! A 1D convolution of an already padded input as one autodiff op on burn-flex, for training
//! (issue #21): DEFE's conv encoder (paper §3.2, `camd/conv_encoder.rs`).
//!
//! burn computes a conv1d's weight gradient with its generic `conv1d_weight_backward`, which
//! burn-flex runs as a direct 3D convolution: 9 % of a paper-size training step, more than the
//! conv's forward and input gradient together. Here every kernel tap `j` is a GEMM on strided
//! views of the saved tensors, clip by clip, with `X_b[:, j::s]` the input's columns that tap
//! reads (stride `s`):
//! - forward: `Y_b = b + Σ_j W_j · X_b[:, j::s]`;
//! - backward: `dW_j = Σ_b G_b · X_b[:, j::s]ᵀ`, `dX_b[:, j::s] += W_jᵀ · G_b`, `db = Σ_{b,t} G`.
//!
//! Only the plain case is taken (one group, dilation 1, no padding: `conv_prepadded` writes the
//! padding into the input); anything else keeps burn's op.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use burn::tensor::Tensor;
use burn_flex::{Flex, FlexTensor};

use super::flex_autodiff::{
    dims_of, finish_keeping_input_and_weight, flex_tensor, is_flex_autodiff, primitive, row_major,
    FlexAutodiff,
};
use super::matmul::{matmul, Mat, Strides};

/// `conv1d(x, weight, bias)` with stride `stride`, no padding, dilation 1 and one group, as one
/// op: `None` (the caller runs burn's) unless every tensor is an `f32` burn-flex autodiff tensor
/// and the shapes fit.
///
/// # Shapes
/// - `x`: `(B, C_in, L)`, `weight`: `(C_out, C_in, K)`, `bias`: `(C_out)`
/// - output: `(B, C_out, (L − K) / stride + 1)`
pub fn conv1d(
    x: &Tensor<3>,
    weight: &Tensor<3>,
    bias: Option<&Tensor<1>>,
    stride: usize,
) -> Option<Tensor<3>> {
    let ([_, c_in, len], [c_out, w_in, kernel]) = (x.dims(), weight.dims());
    let fits = stride > 0
        && c_in == w_in
        && kernel > 0
        && len >= kernel
        && bias.is_none_or(|b| b.dims() == [c_out]);
    let flex = is_flex_autodiff(x) && is_flex_autodiff(weight) && bias.is_none_or(is_flex_autodiff);
    if !(fits && flex) {
        return None;
    }
    let (x, weight) = (primitive(x.clone()), primitive(weight.clone()));
    Some(match bias {
        Some(bias) => record([x, weight, primitive(bias.clone())], stride),
        None => record([x, weight], stride),
    })
}

/// Runs the forward of `[x, weight]` or `[x, weight, bias]` and records it on the graph.
fn record<const N: usize>(parents: [FloatTensor<FlexAutodiff>; N], stride: usize) -> Tensor<3> {
    let prep = Conv1dBackward::<N> { stride }
        .prepare::<NoCheckpointing>(parents.each_ref().map(|p| p.node()))
        .compute_bound()
        .stateful();
    let bias = parents.get(2).map(|b| b.primitive());
    let output = forward(parents[0].primitive(), parents[1].primitive(), bias, stride);
    finish_keeping_input_and_weight(prep, parents, output)
}

/// The sizes of one conv: `(B, C_in, L)` input, `(C_out, C_in, K)` weight, stride, output length.
#[derive(Clone, Copy, Debug)]
struct Geometry {
    batch: usize,
    c_in: usize,
    len: usize,
    c_out: usize,
    kernel: usize,
    stride: usize,
    l_out: usize,
}

impl Geometry {
    fn of(x: &FlexTensor, weight: &FlexTensor, stride: usize) -> Self {
        let (xd, wd) = (dims_of(x), dims_of(weight));
        let (len, kernel) = (xd[2], wd[2]);
        Self {
            batch: xd[0],
            c_in: xd[1],
            len,
            c_out: wd[0],
            kernel,
            stride,
            l_out: (len - kernel) / stride + 1,
        }
    }

    /// Tap `j` of the `(C_out, C_in, K)` weight as a `(C_out, C_in)` matrix.
    fn tap(&self, j: usize) -> Strides {
        Strides {
            offset: j,
            rows: self.c_out,
            cols: self.c_in,
            row_stride: self.c_in * self.kernel,
            col_stride: self.kernel,
        }
    }

    /// The `(C_in, L_out)` columns of clip `b`'s input that tap `j` reads.
    fn input_columns(&self, b: usize, j: usize) -> Strides {
        Strides {
            offset: b * self.c_in * self.len + j,
            rows: self.c_in,
            cols: self.l_out,
            row_stride: self.len,
            col_stride: self.stride,
        }
    }

    /// Clip `b` of the `(B, C_out, L_out)` output (or its gradient).
    fn output(&self, b: usize) -> Strides {
        Strides {
            offset: b * self.c_out * self.l_out,
            ..Strides::row_major(self.c_out, self.l_out)
        }
    }
}

/// `b + Σ_j W_j · X_b[:, j::s]` for every clip.
fn forward(
    x: &FlexTensor,
    weight: &FlexTensor,
    bias: Option<&FlexTensor>,
    stride: usize,
) -> FlexTensor {
    let (x, weight) = (x.to_contiguous(), weight.to_contiguous());
    let g = Geometry::of(&x, &weight, stride);
    let mut out = vec![0.0f32; g.batch * g.c_out * g.l_out];
    if let Some(bias) = bias {
        let bias = bias.to_contiguous();
        let channels = row_major(&bias).iter().cycle();
        for (row, &value) in out.chunks_exact_mut(g.l_out).zip(channels) {
            row.fill(value);
        }
    }
    let (xv, wv) = (row_major(&x), row_major(&weight));
    for b in 0..g.batch {
        for j in 0..g.kernel {
            let w = Mat {
                data: wv,
                at: g.tap(j),
            };
            let cols = Mat {
                data: xv,
                at: g.input_columns(b, j),
            };
            matmul(&mut out, g.output(b), w, cols, 1.0, true);
        }
    }
    flex_tensor(out, vec![g.batch, g.c_out, g.l_out])
}

/// The backward of [`conv1d`] with `N − 2` biases (0 or 1), from its saved input and weight.
#[derive(Debug)]
struct Conv1dBackward<const N: usize> {
    stride: usize,
}

impl<const N: usize> Backward<Flex, N> for Conv1dBackward<N> {
    /// The forward's `x` and weight.
    type State = (FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, N>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<Flex>(&ops.node).to_contiguous();
        let (x, weight) = (ops.state.0.to_contiguous(), ops.state.1.to_contiguous());
        let g = Geometry::of(&x, &weight, self.stride);
        let (xv, wv, gv) = (row_major(&x), row_major(&weight), row_major(&grad));
        let [x_node, weight_node, ..] = &ops.parents[..] else {
            unreachable!("a conv op has the input and the weight as parents")
        };
        if let Some(node) = x_node {
            let mut dx = vec![0.0f32; g.batch * g.c_in * g.len];
            for b in 0..g.batch {
                let out_grad = Mat {
                    data: gv,
                    at: g.output(b),
                };
                for j in 0..g.kernel {
                    let w_t = Mat {
                        data: wv,
                        at: g.tap(j),
                    }
                    .transposed();
                    matmul(&mut dx, g.input_columns(b, j), w_t, out_grad, 1.0, true);
                }
            }
            grads.register::<Flex>(node.id, flex_tensor(dx, vec![g.batch, g.c_in, g.len]));
        }
        if let Some(node) = weight_node {
            let mut dw = vec![0.0f32; g.c_out * g.c_in * g.kernel];
            for b in 0..g.batch {
                let out_grad = Mat {
                    data: gv,
                    at: g.output(b),
                };
                for j in 0..g.kernel {
                    let cols_t = Mat {
                        data: xv,
                        at: g.input_columns(b, j),
                    }
                    .transposed();
                    matmul(&mut dw, g.tap(j), out_grad, cols_t, 1.0, true);
                }
            }
            grads.register::<Flex>(node.id, flex_tensor(dw, vec![g.c_out, g.c_in, g.kernel]));
        }
        if let Some(Some(node)) = ops.parents.get(2) {
            let mut db = vec![0.0f32; g.c_out];
            for (row, o) in gv.chunks_exact(g.l_out).zip((0..g.c_out).cycle()) {
                db[o] += row.iter().sum::<f32>();
            }
            grads.register::<Flex>(node.id, flex_tensor(db, vec![g.c_out]));
        }
    }
}
