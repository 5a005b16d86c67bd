//! SwiGLU's gate `silu(a) ⊙ b` as one autodiff op on burn-flex, for training (issue #21).
//!
//! SemanticBoost's `FeedForward` (CAMD's SAD layers) computes `w2(silu(w1 x) ⊙ w3 x)`. burn
//! composes the gate from sigmoid, two products and their backward steps, whose sigmoid
//! backward evaluates a scalar `expf` per element again. Here the forward is one pass with the
//! fused kernels' vectorised exp, and the backward one pass from the saved inputs:
//! `da = g ⊙ b ⊙ σ(a) ⊙ (1 + a ⊙ (1 − σ(a)))`, `db = g ⊙ a ⊙ σ(a)`.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::tensor::activation::silu;
use burn::tensor::Tensor;
use burn_flex::{Flex, FlexTensor};

use super::flex_autodiff::{
    contiguous_values, dims_of, flex_tensor, is_flex_autodiff, row_major, FlexAutodiff,
};
use super::kernels::{exp_in_place, silu_times};

/// `silu(gate) ⊙ up` element-wise: the one-op version on `f32` burn-flex autodiff tensors of
/// one shape, burn's tensor ops anywhere else.
///
/// # Shapes
/// - `gate`, `up`, output: the same shape
pub fn swiglu_gate<const D: usize>(gate: Tensor<D>, up: Tensor<D>) -> Tensor<D> {
    if gate.dims() != up.dims() || !is_flex_autodiff(&gate) || !is_flex_autodiff(&up) {
        return silu(gate) * up;
    }
    let gate = gate
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked above");
    let up = up
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked above");
    let prep = SwiGluBackward
        .prepare::<NoCheckpointing>([gate.node(), up.node()])
        .compute_bound()
        .stateful();
    let output = forward(gate.primitive(), up.primitive());
    let output = match prep {
        OpsKind::Tracked(prep) => prep.finish((gate.into_primitive(), up.into_primitive()), output),
        OpsKind::UnTracked(prep) => prep.finish(output),
    };
    Tensor::from_primitive::<FlexAutodiff>(output)
}

/// `σ(x)` element-wise with the vectorised exp.
fn sigmoid(x: &[f32]) -> Vec<f32> {
    let mut s: Vec<f32> = x.iter().map(|v| -v).collect();
    exp_in_place(&mut s);
    s.iter_mut().for_each(|e| *e = 1.0 / (1.0 + *e));
    s
}

/// `a ⊙ σ(a) ⊙ b` (the inference kernel's SwiGLU gate).
fn forward(gate: &FlexTensor, up: &FlexTensor) -> FlexTensor {
    let mut out = contiguous_values(gate);
    let up = up.to_contiguous();
    silu_times(&mut out, row_major(&up));
    flex_tensor(out, dims_of(gate))
}

/// The backward of [`swiglu_gate`], from its saved inputs.
#[derive(Debug)]
struct SwiGluBackward;

impl Backward<Flex, 2> for SwiGluBackward {
    /// The forward's `gate` and `up`.
    type State = (FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [gate_node, up_node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (gate, up) = ops.state;
        let dims = dims_of(&gate);
        let (gate, up, grad) = (
            gate.to_contiguous(),
            up.to_contiguous(),
            grad.to_contiguous(),
        );
        let (a, b, g) = (row_major(&gate), row_major(&up), row_major(&grad));
        let s = sigmoid(a);
        if let Some(node) = gate_node {
            let da = (0..a.len())
                .map(|i| g[i] * b[i] * s[i] * (1.0 + a[i] * (1.0 - s[i])))
                .collect();
            grads.register::<Flex>(node.id, flex_tensor(da, dims.clone()));
        }
        if let Some(node) = up_node {
            let db = (0..a.len()).map(|i| g[i] * a[i] * s[i]).collect();
            grads.register::<Flex>(node.id, flex_tensor(db, dims));
        }
    }
}
