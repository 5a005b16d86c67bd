//! Borrowed `f32` views of burn-flex tensors, so the fused kernels read weights and activations
//! in place instead of copying them out through `TensorData` (a paper-size CAMD forward would
//! otherwise copy ≈ 130 MB of weights per clip).

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Bool, Tensor, TensorData};
use burn_flex::{Flex, FlexTensor};

use std::ops::Range;
use std::sync::Arc;

use super::matmul::{matmul, Mat, Strides};
use super::packed::{packed_weight, PackedWeight};

/// An `f32` burn-flex tensor whose elements are one contiguous row-major run.
#[derive(Debug)]
pub struct HostTensor {
    tensor: FlexTensor,
    start: usize,
    end: usize,
    /// Whether `tensor` is a contiguous copy made for this borrow (not the parameter's storage).
    copied: bool,
}

impl HostTensor {
    /// The flex tensor behind `tensor`, made contiguous if it is a strided view; `None` when the
    /// tensor is not an `f32` burn-flex inference tensor.
    pub fn borrow<const D: usize>(tensor: Tensor<D>) -> Option<Self> {
        let flex = tensor.try_into_primitive::<Flex>().ok()?;
        if flex.dtype() != burn::tensor::DType::F32 {
            return None;
        }
        let copied = !flex.is_contiguous();
        let flex = if copied { flex.to_contiguous() } else { flex };
        let (start, end) = flex.layout().contiguous_offsets()?;
        Some(Self {
            tensor: flex,
            start,
            end,
            copied,
        })
    }

    /// [`Self::borrow`] of an optional parameter (a bias, a LayerNorm shift, a RoPE table):
    /// `Some(None)` when there is none, `None` when there is one that cannot be borrowed.
    pub fn borrow_optional<const D: usize>(
        param: Option<&Param<Tensor<D>>>,
    ) -> Option<Option<Self>> {
        match param {
            Some(p) => Self::borrow(p.val()).map(Some),
            None => Some(None),
        }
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

/// Clip `b` of a buffer holding `batch` equally long clips one after another.
pub fn clip<T>(values: &[T], batch: usize, b: usize) -> &[T] {
    let len = values.len() / batch;
    &values[b * len..(b + 1) * len]
}

/// Clip `b` of a buffer holding `batch` equally long clips, mutably.
pub fn clip_mut<T>(values: &mut [T], batch: usize, b: usize) -> &mut [T] {
    let len = values.len() / batch;
    &mut values[b * len..(b + 1) * len]
}

/// `forward_clip(b, z_b)` for every clip `b` of `z`, gathered into a tensor on `z`'s device
/// (`None` when `z` cannot be borrowed).
///
/// # Shapes
/// - `z`: `(B, S, D)`; `z_b` and each output: `(S, D)` row-major
/// - output: `(B, S, D)`
pub fn map_clips(
    z: &Tensor<3>,
    forward_clip: impl Fn(usize, &[f32]) -> Vec<f32>,
) -> Option<Tensor<3>> {
    let dims = z.dims();
    let values = HostTensor::borrow(z.clone())?;
    let mut out = Vec::with_capacity(values.values().len());
    for b in 0..dims[0] {
        out.extend(forward_clip(b, clip(values.values(), dims[0], b)));
    }
    Some(Tensor::from_data(TensorData::new(out, dims), &z.device()))
}

/// A `(B, K)` key mask as one `bool` per key (`true` = excluded), clip after clip.
pub fn mask_values(mask: &Tensor<2, Bool>) -> Vec<bool> {
    // Through Int: bool storage differs between backends, integers convert everywhere.
    let data = mask.clone().int().into_data();
    data.iter::<i64>().map(|v| v != 0).collect()
}

/// A linear layer's `(in, out)` weight and optional `(out)` bias, borrowed, with the weight's
/// cached panels when this CPU has packed kernels.
pub struct HostLinear {
    weight: HostTensor,
    bias: Option<HostTensor>,
    packed: Option<Arc<PackedWeight>>,
}

impl HostLinear {
    /// `None` when a parameter is not an `f32` burn-flex tensor.
    pub fn borrow(linear: &Linear) -> Option<Self> {
        let weight = HostTensor::borrow(linear.weight.val())?;
        let packed = match weight.dims() {
            // A fresh contiguous copy has a new buffer every call: not worth caching.
            &[_, d_out] if !weight.copied => {
                packed_weight(&weight.tensor, weight.start, weight.values(), d_out)
            }
            _ => None,
        };
        Some(Self {
            weight,
            bias: HostTensor::borrow_optional(linear.bias.as_ref())?,
            packed,
        })
    }

    /// Input width.
    pub fn in_features(&self) -> usize {
        self.weight.dims()[0]
    }

    /// Output width.
    pub fn out_features(&self) -> usize {
        self.weight.dims()[1]
    }

    /// `out = x·W + b` (`accumulate = false`) or `out += x·W + b` (a residual).
    ///
    /// # Shapes
    /// - `x`: `(rows, in)`, `out`: `(rows, out)`, both row-major
    pub fn apply(&self, x: &[f32], out: &mut [f32], accumulate: bool) {
        let d_in = self.in_features();
        let accumulate = self.start_with_bias(out, accumulate);
        self.multiply_block(x, d_in, 0..d_in, out, accumulate);
    }

    /// [`Self::apply`] (no residual) for rows that all end in the same values up to a per-row
    /// scale: row `r` of `x` is `[x_r[..start], scales[r] · tail]`. The shared part's product
    /// `tail · W[start..]` is computed once, so the GEMM only covers the first `start` columns.
    ///
    /// # Shapes
    /// - `x`: `(rows, in)`, `tail`: `(in − start)`, `scales`: `(rows)`, `out`: `(rows, out)`
    pub fn apply_shared_tail(
        &self,
        x: &[f32],
        (start, tail, scales): (usize, &[f32], &[f32]),
        out: &mut [f32],
    ) {
        let d_in = self.in_features();
        assert_eq!(start + tail.len(), d_in, "shared tail width");
        let mut tail_product = vec![0.0; self.out_features()];
        self.multiply_block(tail, tail.len(), start..d_in, &mut tail_product, false);
        let accumulate = self.start_with_bias(out, false);
        self.multiply_block(x, d_in, 0..start, out, accumulate);
        for (row, &scale) in out.chunks_exact_mut(tail_product.len()).zip(scales) {
            row.iter_mut()
                .zip(&tail_product)
                .for_each(|(o, t)| *o += scale * t);
        }
    }

    /// Writes (or adds) the bias into `out`; whether the product must then be accumulated.
    fn start_with_bias(&self, out: &mut [f32], accumulate: bool) -> bool {
        let Some(bias) = &self.bias else {
            return accumulate;
        };
        for row in out.chunks_exact_mut(self.out_features()) {
            for (o, &b) in row.iter_mut().zip(bias.values()) {
                *o = if accumulate { *o + b } else { b };
            }
        }
        true
    }

    /// `out (+)= x[:, ..depth.len()] · W[depth, :]` with `x` rows `x_stride` apart: on the
    /// cached panels, or through the `gemm` crate on views when this CPU has no packed kernels.
    fn multiply_block(
        &self,
        x: &[f32],
        x_stride: usize,
        depth: Range<usize>,
        out: &mut [f32],
        accumulate: bool,
    ) {
        if let Some(packed) = &self.packed {
            return packed.multiply_rows(x, x_stride, depth, out, accumulate);
        }
        let d_out = self.out_features();
        let rows = out.len() / d_out;
        let weight = &self.weight.values()[depth.start * d_out..depth.end * d_out];
        let w = Mat::row_major(weight, depth.len(), d_out);
        let x_rows = Mat::row_major(x, rows, x_stride).columns(0, depth.len());
        matmul(
            out,
            Strides::row_major(rows, d_out),
            x_rows,
            w,
            1.0,
            accumulate,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::LinearConfig;
    use burn::tensor::Device;

    fn packed_of(linear: &HostLinear) -> Option<&Arc<PackedWeight>> {
        linear.packed.as_ref()
    }

    #[test]
    fn a_weight_is_packed_once_and_let_go_with_its_model() {
        let device = Device::flex();
        let model = LinearConfig::new(64, 48).init(&device);
        let first = HostLinear::borrow(&model).expect("flex linear");
        let Some(packed) = packed_of(&first) else {
            eprintln!("NOTICE: no packed kernels on this CPU: nothing is cached, nothing to test");
            return;
        };
        let again = HostLinear::borrow(&model).expect("flex linear");
        assert!(Arc::ptr_eq(packed, packed_of(&again).expect("cached")));
        let weight = (first.weight.values().as_ptr(), first.weight.values().len());
        assert!(super::super::packed::is_cached(weight.0, weight.1));
        drop((first, again, model));
        // The next weight packed purges the one nothing holds any more.
        let other = LinearConfig::new(8, 5).init(&device);
        let _ = HostLinear::borrow(&other).expect("flex linear");
        assert!(!super::super::packed::is_cached(weight.0, weight.1));
    }
}
