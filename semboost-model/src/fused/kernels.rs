//! Row-wise kernels of the pre-norm layer on `f32` slices: RMSNorm, masked softmax,
//! SiLU·gate, ReLU and llama-layout rotary positions. Each is one pass over its rows, written so
//! the compiler vectorises it; burn-flex needs several passes (and a buffer) per op.

/// RMSNorm of every row of `x` into `out`: `x / sqrt(mean(x²) + eps) · gamma`.
///
/// # Shapes
/// - `x`, `out`: `(rows, d)` row-major, `gamma`: `(d)`
pub fn rms_norm_rows(x: &[f32], gamma: &[f32], eps: f32, out: &mut [f32]) {
    let d = gamma.len();
    assert_eq!(x.len(), out.len(), "norm input and output lengths");
    for (row, dst) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
        let mean_square = row.iter().map(|v| v * v).sum::<f32>() / d as f32;
        let rms = (mean_square + eps).sqrt();
        for ((o, &v), &g) in dst.iter_mut().zip(row).zip(gamma) {
            *o = v / rms * g;
        }
    }
}

/// Softmax of every `cols`-wide row of `scores`, in place, over the keys not excluded by
/// `excluded` (`true` = masked out, one flag per column). A row with every key excluded becomes
/// zeros (burn-flex's attention does the same; the output row is then zero).
pub fn softmax_rows(scores: &mut [f32], cols: usize, excluded: Option<&[bool]>) {
    for row in scores.chunks_exact_mut(cols) {
        if let Some(mask) = excluded {
            for (s, &out) in row.iter_mut().zip(mask) {
                if out {
                    *s = f32::NEG_INFINITY;
                }
            }
        }
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        if max == f32::NEG_INFINITY {
            row.fill(0.0);
            continue;
        }
        let mut sum = 0.0;
        for s in row.iter_mut() {
            *s = (*s - max).exp();
            sum += *s;
        }
        let inv = 1.0 / sum;
        row.iter_mut().for_each(|s| *s *= inv);
    }
}

/// `gate = silu(gate) · up` element-wise (SwiGLU's hidden layer), `silu(x) = x / (1 + e^−x)`.
pub fn silu_times(gate: &mut [f32], up: &[f32]) {
    assert_eq!(gate.len(), up.len(), "SwiGLU gate and up lengths");
    for (g, &u) in gate.iter_mut().zip(up) {
        *g = *g / (1.0 + (-*g).exp()) * u;
    }
}

/// `x = silu(x)` element-wise.
pub fn silu(x: &mut [f32]) {
    x.iter_mut().for_each(|v| *v /= 1.0 + (-*v).exp());
}

/// `x = max(x, 0)` element-wise.
pub fn relu(x: &mut [f32]) {
    x.iter_mut().for_each(|v| *v = v.max(0.0));
}

/// Rotates the adjacent pairs `(x[2i], x[2i+1])` of every head of every row by the angle of
/// the row's position: row `p` uses `table[p]` = `[cos θ_0, sin θ_0, cos θ_1, …]` (`hd/2` pairs,
/// the checkpoint's `freqs_cis` layout).
///
/// # Shapes
/// - `x`: `(rows, heads · hd)` row-major; `table`: `(≥ rows, hd/2, 2)`
pub fn rotate_pairs(x: &mut [f32], width: usize, head_dim: usize, table: &[f32]) {
    for (p, row) in x.chunks_exact_mut(width).enumerate() {
        let angles = &table[p * head_dim..(p + 1) * head_dim];
        for head in row.chunks_exact_mut(head_dim) {
            for (pair, cs) in head.chunks_exact_mut(2).zip(angles.chunks_exact(2)) {
                let (even, odd) = (pair[0], pair[1]);
                pair[0] = even * cs[0] - odd * cs[1];
                pair[1] = odd * cs[0] + even * cs[1];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_norm_follows_its_formula() {
        let x = [1.0f32, -2.0, 3.0, 0.5];
        let gamma = [1.0f32, 2.0, 0.5, 1.0];
        let mut out = [0.0; 4];
        rms_norm_rows(&x, &gamma, 1e-6, &mut out);
        let rms = ((1.0f32 + 4.0 + 9.0 + 0.25) / 4.0 + 1e-6).sqrt();
        for j in 0..4 {
            assert!((out[j] - x[j] / rms * gamma[j]).abs() < 1e-6);
        }
    }

    #[test]
    fn softmax_skips_excluded_keys_and_zeroes_fully_masked_rows() {
        let mut s = vec![1.0f32, 2.0, 3.0, 1.0, 2.0, 3.0];
        softmax_rows(&mut s, 3, Some(&[false, true, false]));
        let e = (1.0f32 - 3.0).exp();
        assert!((s[0] - e / (1.0 + e)).abs() < 1e-6 && s[1] == 0.0);
        assert!((s[0] + s[2] - 1.0).abs() < 1e-6);
        let mut all = vec![1.0f32, 2.0];
        softmax_rows(&mut all, 2, Some(&[true, true]));
        assert_eq!(all, vec![0.0, 0.0]);
    }

    #[test]
    fn rotation_by_a_quarter_turn_maps_pairs_to_their_perpendicular() {
        // One row, two heads of width 2, angle π/2.
        let mut x = vec![1.0f32, 0.0, 0.0, 2.0];
        rotate_pairs(&mut x, 4, 2, &[0.0, 1.0]);
        assert_eq!(x, vec![0.0, 1.0, -2.0, 0.0]);
    }
}
