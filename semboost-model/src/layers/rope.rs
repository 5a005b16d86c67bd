//! Rotary position embedding in the llama layout used by SemanticBoost's `llama_decoder_rope`
//! (ncamd): adjacent pairs `(x[2i], x[2i+1])` are rotated by `p·θ_i`, `θ_i = 10000^(−2i/hd)`,
//! applied to queries and keys after the head split, never to values
//! (reference: `testdata/reference/denoisers/README.md`, "ncamd").
//!
//! The angle table is a per-layer checkpoint tensor `freqs_cis` of shape `(rows, hd/2, 2)` =
//! `[cos, sin]`; it is loaded from checkpoints (so the stored float32 values are used) and built
//! here for freshly initialised models.

use burn::module::Param;
use burn::tensor::{Device, Tensor, TensorData};

/// RoPE base of llama / SemanticBoost.
pub const ROPE_THETA: f64 = 10000.0;

/// Builds the `(rows, hd/2, 2)` `[cos, sin]` table as llama's `precompute_freqs_cis` does
/// (float32 angles `p · θ_i`).
///
/// # Shapes
/// - output: `rows * hd/2 * 2` values, row-major
pub fn rope_table_values(rows: usize, head_dim: usize) -> Vec<f32> {
    let half = head_dim / 2;
    let thetas: Vec<f32> = (0..half)
        .map(|i| 1.0 / (ROPE_THETA as f32).powf((2 * i) as f32 / head_dim as f32))
        .collect();
    let mut out = Vec::with_capacity(rows * half * 2);
    for p in 0..rows {
        for &theta in &thetas {
            let angle = p as f32 * theta;
            out.push(angle.cos());
            out.push(angle.sin());
        }
    }
    out
}

/// A fixed (not trained) `freqs_cis` parameter `(rows, hd/2, 2)`.
pub type RopeTable = Param<Tensor<3>>;

/// Builds a fixed RoPE table parameter (gradients off: it is a constant that checkpoints store).
pub fn init_rope_table(rows: usize, head_dim: usize, device: &Device) -> RopeTable {
    let data = TensorData::new(rope_table_values(rows, head_dim), [rows, head_dim / 2, 2]);
    Param::from_tensor(Tensor::from_data(data, device)).set_require_grad(false)
}

/// cos/sin of the positions `0..len`, broadcastable against `(B, H, len, hd/2, 1)`.
#[derive(Clone, Debug)]
pub struct RotaryPositions {
    cos: Tensor<5>,
    sin: Tensor<5>,
    /// Rows `0..len` of the table, `(len, hd/2, 2)`.
    rows: Tensor<3>,
}

impl RotaryPositions {
    /// Takes rows `0..len` of a `freqs_cis` table.
    ///
    /// # Shapes
    /// - `table`: `(rows ≥ len, hd/2, 2)`
    pub fn from_table(table: &Tensor<3>, len: usize) -> Self {
        let rows = table.clone().narrow(0, 0, len);
        let cos = rows.clone().narrow(2, 0, 1).unsqueeze_dims::<5>(&[0, 1]);
        let sin = rows.clone().narrow(2, 1, 1).unsqueeze_dims::<5>(&[0, 1]);
        Self { cos, sin, rows }
    }

    /// The `[cos, sin]` values of rows `0..len`, row-major (`(len, hd/2, 2)`, the layout of
    /// `fused::kernels::rotate_pairs`); `None` when they cannot be read as `f32`.
    pub fn angles(&self) -> Option<Vec<f32>> {
        self.rows
            .clone()
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .ok()
    }

    /// Rotates adjacent pairs of the head vectors.
    ///
    /// # Shapes
    /// - `x`: `(B, H, len, hd)`
    /// - output: `(B, H, len, hd)`
    pub fn rotate(&self, x: Tensor<4>) -> Tensor<4> {
        let [b, h, s, hd] = x.dims();
        let pairs = x.reshape([b, h, s, hd / 2, 2]);
        let even = pairs.clone().narrow(4, 0, 1);
        let odd = pairs.narrow(4, 1, 1);
        let rot_even = even.clone() * self.cos.clone() - odd.clone() * self.sin.clone();
        let rot_odd = odd * self.cos.clone() + even * self.sin.clone();
        Tensor::cat(vec![rot_even, rot_odd], 4).reshape([b, h, s, hd])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_rows_hold_cos_and_sin_of_position_times_theta() {
        let t = rope_table_values(3, 4);
        // Row 0: angle 0.
        assert_eq!(&t[0..4], &[1.0, 0.0, 1.0, 0.0]);
        // Row 2, i = 1: θ_1 = 10000^(-2/4) = 0.01.
        let (c, s) = (t[2 * 4 + 2], t[2 * 4 + 3]);
        assert!((c - 0.02f32.cos()).abs() < 1e-7 && (s - 0.02f32.sin()).abs() < 1e-7);
    }
}
