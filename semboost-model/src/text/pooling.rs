//! Pooling of per-token states into one sentence vector.

use burn::tensor::{Bool, Int, Tensor, TensorData};

/// Smallest token count divided by, so an all-padding row gives zeros instead of NaN
/// (sentence-transformers clamps the same way).
const MIN_TOKEN_COUNT: f32 = 1e-9;

/// Mean of the real tokens' states (sentence-transformers' mean pooling).
///
/// # Shapes
/// - `states`: `(B, K, D)`, `mask`: `(B, K)` → `(B, D)`
pub fn masked_mean(states: Tensor<3>, mask: Tensor<2, Bool>) -> Tensor<2> {
    let [batch, len, _] = states.dims();
    let weights = mask.float().reshape([batch, len, 1]);
    let sum = (states * weights.clone()).sum_dim(1).squeeze_dim::<2>(1);
    let count = weights
        .sum_dim(1)
        .squeeze_dim::<2>(1)
        .clamp_min(MIN_TOKEN_COUNT);
    sum / count
}

/// The state at one position per row (CLIP's end-of-text pooling).
///
/// # Shapes
/// - `states`: `(B, K, D)`, `positions`: B indices < K → `(B, D)`
pub fn take_positions(states: Tensor<3>, positions: &[usize]) -> Tensor<2> {
    let [batch, _, width] = states.dims();
    let index: Vec<i64> = positions
        .iter()
        .flat_map(|&p| std::iter::repeat_n(p as i64, width))
        .collect();
    let index =
        Tensor::<3, Int>::from_data(TensorData::new(index, [batch, 1, width]), &states.device());
    states.gather(1, index).reshape([batch, width])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_skips_padding_and_take_picks_rows() {
        let device = crate::test_device();
        let states = Tensor::<3>::from_data(
            TensorData::new(vec![1.0f32, 2.0, 3.0, 4.0, 100.0, 100.0], [1, 3, 2]),
            &device,
        );
        let mask =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![true, true, false], [1, 3]), &device);
        assert_eq!(
            masked_mean(states.clone(), mask)
                .into_data()
                .try_into_vec::<f32>()
                .unwrap(),
            [2.0, 3.0]
        );
        assert_eq!(
            take_positions(states, &[1])
                .into_data()
                .try_into_vec::<f32>()
                .unwrap(),
            [3.0, 4.0]
        );
    }
}
