//! The fixed sinusoid table of MDM / SemanticBoost (`PositionalEncoding.pe`), used for the
//! timestep embedding input and the additive positional encoding
//! (reference: `testdata/reference/denoisers/README.md`, "Forward contracts").
//!
//! `pe[p, 2i] = sin(p·w_i)`, `pe[p, 2i+1] = cos(p·w_i)`, `w_i = exp(2i·(−ln 10000 / D))`.
//! Sin and cos are **interleaved**, not concatenated. The arithmetic follows PyTorch's float32
//! order of operations so the table matches the reference bit for bit where libm agrees.

/// Rows of the reference table (`max_len` of `PositionalEncoding`).
pub const SINUSOID_ROWS: usize = 5000;

/// Builds the `(rows, d)` table, row-major.
///
/// # Shapes
/// - output: `rows * d` values, row `p` at `[p*d .. (p+1)*d]`
pub fn sinusoid_table(rows: usize, d: usize) -> Vec<f32> {
    let scale = (-(10000.0f64).ln() / d as f64) as f32;
    let freqs: Vec<f32> = (0..d.div_ceil(2))
        .map(|i| ((2 * i) as f32 * scale).exp())
        .collect();
    let mut table = vec![0.0f32; rows * d];
    for (p, row) in table.chunks_exact_mut(d).enumerate() {
        for (i, &w) in freqs.iter().enumerate() {
            let angle = p as f32 * w;
            row[2 * i] = angle.sin();
            if 2 * i + 1 < d {
                row[2 * i + 1] = angle.cos();
            }
        }
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleaves_sin_and_cos() {
        let t = sinusoid_table(3, 4);
        // Row 0: sin 0 = 0, cos 0 = 1 alternating.
        assert_eq!(&t[0..4], &[0.0, 1.0, 0.0, 1.0]);
        // Row 1, pair 0 has w_0 = 1.
        assert!((t[4] - 1f32.sin()).abs() < 1e-7);
        assert!((t[5] - 1f32.cos()).abs() < 1e-7);
        // Pair 1 has w_1 = 10000^(-2/4) = 0.01.
        assert!((t[6] - 0.01f32.sin()).abs() < 1e-7);
    }
}
