//! Glue shared by the training ops of `fused/` (issue #21): which tensors they take (`f32`
//! tensors of burn-flex's autodiff backend) and row-major `f32` access to burn-flex tensors.
//!
//! Why own ops at all: on `Autodiff<Flex>` burn composes softmax, RMSNorm and SwiGLU's gate
//! from 3–10 element-wise ops each, every one a pass over memory and an autodiff node whose
//! backward is more passes (and a scalar `expf` per element for sigmoid and exp). One op with a
//! hand-written backward does each in one pass forward and one backward.

use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::autodiff::ops::{Backward, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::tensor::FloatTensor;
use burn::tensor::{DType, Tensor, TensorData};
use burn_flex::{Flex, FlexTensor};

/// burn-flex's autodiff backend, as `Device::flex().autodiff()` makes it.
pub type FlexAutodiff = Autodiff<Flex>;

/// Whether `tensor` is an `f32` tensor of burn-flex's autodiff backend (the ops' domain).
pub fn is_flex_autodiff<const D: usize>(tensor: &Tensor<D>) -> bool {
    tensor.dtype() == DType::F32 && tensor.clone().try_into_primitive::<FlexAutodiff>().is_ok()
}

/// The autodiff primitive of a tensor [`is_flex_autodiff`] accepted.
pub fn primitive<const D: usize>(tensor: Tensor<D>) -> FloatTensor<FlexAutodiff> {
    tensor
        .try_into_primitive::<FlexAutodiff>()
        .expect("checked by is_flex_autodiff")
}

/// Finishes a prepared op whose backward keeps its first two parents (the input and the weight
/// of [`super::linear`] and [`super::conv1d`]); an untracked op keeps nothing.
pub fn finish_keeping_input_and_weight<BO, const N: usize, const D: usize>(
    prep: OpsKind<BO, Flex, (FlexTensor, FlexTensor), NoCheckpointing, N>,
    parents: [FloatTensor<FlexAutodiff>; N],
    output: FlexTensor,
) -> Tensor<D>
where
    BO: Backward<Flex, N, State = (FlexTensor, FlexTensor)>,
{
    let output = match prep {
        OpsKind::Tracked(prep) => {
            let mut parents = parents.into_iter();
            let mut next = || {
                parents
                    .next()
                    .expect("the input and the weight")
                    .into_primitive()
            };
            let state = (next(), next());
            prep.finish(state, output)
        }
        OpsKind::UnTracked(prep) => prep.finish(output),
    };
    Tensor::from_primitive::<FlexAutodiff>(output)
}

/// A copy of the elements of `x` in row-major order.
pub fn contiguous_values(x: &FlexTensor) -> Vec<f32> {
    row_major(&x.to_contiguous()).to_vec()
}

/// The elements of the contiguous tensor `x`, borrowed.
pub fn row_major(x: &FlexTensor) -> &[f32] {
    let (start, end) = x
        .layout()
        .contiguous_offsets()
        .expect("to_contiguous gives a contiguous layout");
    &x.storage::<f32>()[start..end]
}

/// The dimensions of `x`.
pub fn dims_of(x: &FlexTensor) -> Vec<usize> {
    x.layout().shape().iter().copied().collect()
}

/// A contiguous `f32` burn-flex tensor of `values`.
pub fn flex_tensor(values: Vec<f32>, dims: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, dims))
}
