//! Row-major `f32` access to burn-flex tensors for the training step's one-pass updates
//! ([`crate::train::adamw`], [`crate::train::grad_sum`]), which work on whole buffers instead of
//! composing burn's tensor ops.

use burn::tensor::{DType, Tensor, TensorData};
use burn_flex::{Flex, FlexTensor};

/// Elements per rayon task of a one-pass update: tensors up to this size stay on the calling
/// thread, larger ones are split into chunks of it.
pub(crate) const ELEMENTS_PER_TASK: usize = 1 << 15;

/// The `f32` burn-flex tensor behind `tensor` (sharing its buffer), copied to a contiguous
/// one if it is a strided view; `None` for another backend or dtype.
pub(crate) fn contiguous_f32<const D: usize>(tensor: &Tensor<D>) -> Option<FlexTensor> {
    if tensor.dtype() != DType::F32 {
        return None;
    }
    let flex = tensor.clone().try_into_primitive::<Flex>().ok()?;
    Some(if flex.is_contiguous() {
        flex
    } else {
        flex.to_contiguous()
    })
}

/// `tensor` back as a burn tensor.
pub(crate) fn from_flex<const D: usize>(tensor: FlexTensor) -> Tensor<D> {
    Tensor::from_primitive::<Flex>(tensor)
}

/// The elements of a contiguous `f32` tensor (as [`contiguous_f32`] gives), borrowed.
pub(crate) fn values(tensor: &FlexTensor) -> &[f32] {
    tensor
        .as_slice::<f32>()
        .unwrap_or_else(|| unreachable!("contiguous_f32 gives contiguous f32 tensors"))
}

/// A contiguous `f32` tensor whose buffer may be written in place: its own when nothing else
/// holds it and it spans the whole buffer, else a copy.
pub(crate) fn in_place(tensor: FlexTensor) -> FlexTensor {
    let whole = tensor.layout().contiguous_offsets() == Some((0, tensor.storage::<f32>().len()));
    if tensor.is_unique() && whole {
        tensor
    } else {
        FlexTensor::from_data(TensorData::new(
            values(&tensor).to_vec(),
            tensor.layout().shape().clone(),
        ))
    }
}
