//! Host ⇄ tensor helpers shared by the sampling front ends (long motions, editing): the frame
//! mask of a padded batch and reading a sample back into host rows.

use burn::tensor::{Bool, Device, Tensor, TensorData};

use crate::error::{DiffusionError, Result};

/// `(B, window)` mask, `true` at the first `lengths[b]` frames of row b.
pub(crate) fn frame_mask(lengths: &[usize], window: usize, device: &Device) -> Tensor<2, Bool> {
    let flags: Vec<bool> = lengths
        .iter()
        .flat_map(|&len| (0..window).map(move |t| t < len))
        .collect();
    Tensor::from_data(TensorData::new(flags, [lengths.len(), window]), device)
}

/// All values of a `(B, N, F)` sample, row-major.
pub(crate) fn read_back(sample: Tensor<3>) -> Result<Vec<f32>> {
    sample
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| DiffusionError::config(format!("sample read-back: {e:?}")))
}
