//! Borrowed `f32` views of burn-flex tensors, so the fused kernels read weights and activations
//! in place instead of copying them out through `TensorData` (a paper-size CAMD forward would
//! otherwise copy ≈ 130 MB of weights per clip).

use burn::tensor::{Bool, Device, Tensor, TensorData};
use burn_flex::{Flex, FlexTensor};

/// An `f32` burn-flex tensor whose elements are one contiguous row-major run.
#[derive(Debug)]
pub struct HostTensor {
    tensor: FlexTensor,
    start: usize,
    end: usize,
}

impl HostTensor {
    /// The flex tensor behind `tensor`, made contiguous if it is a strided view; `None` when the
    /// tensor is not an `f32` burn-flex inference tensor.
    pub fn borrow<const D: usize>(tensor: Tensor<D>) -> Option<Self> {
        let flex = tensor.try_into_primitive::<Flex>().ok()?;
        if flex.dtype() != burn::tensor::DType::F32 {
            return None;
        }
        let flex = if flex.is_contiguous() {
            flex
        } else {
            flex.to_contiguous()
        };
        let (start, end) = flex.layout().contiguous_offsets()?;
        Some(Self {
            tensor: flex,
            start,
            end,
        })
    }

    /// The elements in row-major order.
    pub fn values(&self) -> &[f32] {
        &self.tensor.storage::<f32>()[self.start..self.end]
    }

    /// The tensor's dimensions.
    pub fn dims(&self) -> &[usize] {
        self.tensor.layout().shape()
    }
}

/// `values` as a tensor of shape `dims` on `device`.
pub fn tensor_from_values<const D: usize>(
    values: Vec<f32>,
    dims: [usize; D],
    device: &Device,
) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, dims), device)
}

/// A `(B, K)` key mask as one `bool` per key (`true` = excluded), clip after clip.
pub fn mask_values(mask: &Tensor<2, Bool>) -> Vec<bool> {
    // Through Int: bool storage differs between backends, integers convert everywhere.
    let data = mask.clone().int().into_data();
    data.iter::<i64>().map(|v| v != 0).collect()
}
