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
        let rms = rms(row, eps);
        for ((o, &v), &g) in dst.iter_mut().zip(row).zip(gamma) {
            *o = v / rms * g;
        }
    }
}

/// `sqrt(mean(row²) + eps)`, RMSNorm's divisor.
pub fn rms(row: &[f32], eps: f32) -> f32 {
    (lane_sum(row, |v| v * v) / row.len() as f32 + eps).sqrt()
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
        let max = lane_max(row);
        if max == f32::NEG_INFINITY {
            row.fill(0.0);
            continue;
        }
        row.iter_mut().for_each(|s| *s -= max);
        exp_in_place(row);
        let inv = 1.0 / lane_sum(row, |v| v);
        row.iter_mut().for_each(|s| *s *= inv);
    }
}

/// The backward of a row softmax of `scale · x`, in place: each `cols`-wide row of `grad` (the
/// output gradient `g`) becomes `scale · y ⊙ (g − Σ g ⊙ y)`, `y` the matching row of
/// `probabilities` (the softmax Jacobian-vector product).
pub fn softmax_backward_rows(grad: &mut [f32], probabilities: &[f32], cols: usize, scale: f32) {
    if cols == 0 {
        return;
    }
    for (g_row, y_row) in grad
        .chunks_exact_mut(cols)
        .zip(probabilities.chunks_exact(cols))
    {
        let dot: f32 = g_row.iter().zip(y_row).map(|(g, y)| g * y).sum();
        g_row
            .iter_mut()
            .zip(y_row)
            .for_each(|(g, &y)| *g = scale * y * (*g - dot));
    }
}

/// LayerNorm of every `d`-wide row of `x`, in place: `(x − mean) / sqrt(var + eps) · gamma +
/// beta` with the population variance (as `burn::nn::LayerNorm` and PyTorch).
///
/// # Shapes
/// - `x`: `(rows, d)` row-major, `gamma`, `beta`: `(d)`
pub fn layer_norm_in_place(x: &mut [f32], gamma: &[f32], beta: Option<&[f32]>, eps: f32) {
    let d = gamma.len();
    for row in x.chunks_exact_mut(d) {
        let mean = lane_sum(row, |v| v) / d as f32;
        let var = lane_sum(row, |v| (v - mean) * (v - mean)) / d as f32;
        let inv_std = 1.0 / (var + eps).sqrt();
        for (j, v) in row.iter_mut().enumerate() {
            *v = (*v - mean) * inv_std * gamma[j] + beta.map_or(0.0, |b| b[j]);
        }
    }
}

/// `x = gelu(x) = x/2 · (1 + erf(x/√2))` element-wise (exact GELU, PyTorch's default), with
/// erf from Abramowitz & Stegun 7.1.26 (absolute error ≤ 1.5e-7) over the vectorised exp.
pub fn gelu(x: &mut [f32]) {
    const P: f32 = 0.327_591_1;
    const A: [f32; 5] = [
        0.254_829_6,
        -0.284_496_74,
        1.421_413_8,
        -1.453_152_1,
        1.061_405_4,
    ];
    let mut e = [0.0f32; EXP_BLOCK];
    for x in x.chunks_mut(EXP_BLOCK) {
        let e = &mut e[..x.len()];
        // e = exp(−u²), u = |x|/√2
        e.iter_mut()
            .zip(x.iter())
            .for_each(|(e, &v)| *e = -(v * v) * 0.5);
        exp_in_place(e);
        for (v, &e) in x.iter_mut().zip(e.iter()) {
            let u = v.abs() * std::f32::consts::FRAC_1_SQRT_2;
            let t = 1.0 / (1.0 + P * u);
            let poly = t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * A[4]))));
            let erf_abs = 1.0 - poly * e;
            let erf = if *v < 0.0 { -erf_abs } else { erf_abs };
            *v = 0.5 * *v * (1.0 + erf);
        }
    }
}

/// Reduction lanes: a sum kept in 16 partial sums vectorises (one running sum is a serial
/// dependency chain the compiler may not reorder).
const LANES: usize = 16;

/// `Σ f(x)` over `x`, in [`LANES`] partial sums.
fn lane_sum(x: &[f32], f: impl Fn(f32) -> f32) -> f32 {
    let mut partial = [0.0f32; LANES];
    let chunks = x.chunks_exact(LANES);
    let tail: f32 = chunks.remainder().iter().map(|&v| f(v)).sum();
    for chunk in chunks {
        for (p, &v) in partial.iter_mut().zip(chunk) {
            *p += f(v);
        }
    }
    partial.iter().sum::<f32>() + tail
}

/// The largest element of `x` (`−∞` for an empty slice), in [`LANES`] partial maxima.
fn lane_max(x: &[f32]) -> f32 {
    let mut partial = [f32::NEG_INFINITY; LANES];
    let chunks = x.chunks_exact(LANES);
    let tail = chunks
        .remainder()
        .iter()
        .copied()
        .fold(f32::NEG_INFINITY, f32::max);
    for chunk in chunks {
        for (p, &v) in partial.iter_mut().zip(chunk) {
            *p = if v > *p { v } else { *p };
        }
    }
    partial.iter().copied().fold(tail, f32::max)
}

/// `gate = silu(gate) · up` element-wise (SwiGLU's hidden layer), `silu(x) = x / (1 + e^−x)`.
pub fn silu_times(gate: &mut [f32], up: &[f32]) {
    assert_eq!(gate.len(), up.len(), "SwiGLU gate and up lengths");
    silu(gate);
    gate.iter_mut().zip(up).for_each(|(g, &u)| *g *= u);
}

/// `x = silu(x)` element-wise.
pub fn silu(x: &mut [f32]) {
    let mut e = [0.0f32; EXP_BLOCK];
    for x in x.chunks_mut(EXP_BLOCK) {
        let e = &mut e[..x.len()];
        e.iter_mut().zip(x.iter()).for_each(|(e, &x)| *e = -x);
        exp_in_place(e);
        x.iter_mut().zip(e.iter()).for_each(|(x, &e)| *x /= 1.0 + e);
    }
}

/// Elements per stack block of the SiLU kernels.
const EXP_BLOCK: usize = 256;

/// `x = e^x` element-wise, to ≈ 2 ulp (libm's `expf` one element at a time was 4 % of a CAMD
/// forward). Inputs below −87.3 give 0 (`−∞` included), above 88.7 give `+∞`.
pub fn exp_in_place(x: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F (checked just above).
        unsafe { exp_avx512(x) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        unsafe { exp_avx2(x) };
        return;
    }
    exp_loop(x);
}

/// [`exp_loop`] compiled for AVX-512 (the loop is vectorised by the compiler).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn exp_avx512(x: &mut [f32]) {
    exp_loop(x);
}

/// [`exp_loop`] compiled for AVX2 + FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_avx2(x: &mut [f32]) {
    exp_loop(x);
}

/// Branch-free `e^x`: `x = n·ln2 + r` with `|r| ≤ ln2/2` (Cody–Waite, two-part ln2), `e^r` by a
/// degree-6 Taylor polynomial, `2^n` written into the exponent bits.
#[inline(always)]
fn exp_loop(x: &mut [f32]) {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // 1.5·2^23: adding and subtracting it rounds to the nearest integer.
    const ROUND: f32 = 12_582_912.0;
    for v in x.iter_mut() {
        let input = *v;
        let clamped = input.clamp(-87.3, 88.7);
        let shifted = clamped * LOG2_E + ROUND;
        let n = shifted - ROUND;
        let r = (clamped - n * LN2_HI) - n * LN2_LO;
        let p = 1.0 / 720.0;
        let p = p * r + 1.0 / 120.0;
        let p = p * r + 1.0 / 24.0;
        let p = p * r + 1.0 / 6.0;
        let p = p * r + 0.5;
        let p = p * r + 1.0;
        let p = p * r + 1.0;
        // n sits in the low mantissa bits of `shifted`: integer ops only (an `as i32` cast
        // saturates element by element and keeps the loop scalar).
        let biased = shifted
            .to_bits()
            .wrapping_sub(ROUND.to_bits())
            .wrapping_add(127);
        let scale = f32::from_bits(biased << 23);
        let e = p * scale;
        *v = if input < -87.3 {
            0.0
        } else if input > 88.7 {
            f32::INFINITY
        } else {
            e
        };
    }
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

    /// Every compiled variant of the exp kernel this CPU can run, by name. Machines differ
    /// (AVX-512 on one, AVX2 only on another), so each variant is checked where it can run,
    /// not only the one `exp_in_place` dispatches to; the ones skipped are printed.
    fn exp_variants() -> Vec<(&'static str, fn(&mut [f32]))> {
        let mut variants: Vec<(&'static str, fn(&mut [f32]))> = vec![("scalar loop", exp_loop)];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: only called on this CPU, which has AVX2 and FMA.
                variants.push(("avx2+fma", |x| unsafe { exp_avx2(x) }));
            } else {
                eprintln!("NOTICE: CPU lacks AVX2+FMA: the avx2 exp kernel is not tested here");
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: only called on this CPU, which has AVX-512F.
                variants.push(("avx512f", |x| unsafe { exp_avx512(x) }));
            } else {
                eprintln!("NOTICE: CPU lacks AVX-512F: the avx512 exp kernel is not tested here");
            }
        }
        variants.push(("dispatch", exp_in_place));
        variants
    }

    #[test]
    fn exp_matches_libm_over_the_whole_range() {
        let mut xs: Vec<f32> = (-8800..=8800).map(|i| i as f32 * 0.01).collect();
        xs.extend([-200.0, -87.5, f32::NEG_INFINITY, 0.0, -0.0, 1e-8, 88.0]);
        for (name, exp) in exp_variants() {
            let mut got = xs.clone();
            exp(&mut got);
            for (&x, &e) in xs.iter().zip(&got) {
                let want = x.exp();
                if x < -87.3 {
                    assert!(
                        e == 0.0 && want <= (-87.3f32).exp(),
                        "{name}: exp({x}) = {e}: flushed to 0"
                    );
                    continue;
                }
                let gap = (e - want).abs();
                assert!(
                    gap <= 4.0 * f32::EPSILON * want,
                    "{name}: exp({x}) = {e}, libm {want}"
                );
            }
        }
        let mut silu_x = vec![-3.0f32, 0.0, 2.5];
        silu(&mut silu_x);
        for (s, x) in silu_x.iter().zip([-3.0f32, 0.0, 2.5]) {
            assert!((s - x / (1.0 + (-x).exp())).abs() < 1e-6);
        }
    }

    #[test]
    fn lane_reductions_cover_every_element_including_the_tail() {
        let x: Vec<f32> = (0..37).map(|i| (i as f32 * 0.7).sin()).collect();
        let sum: f32 = x.iter().sum();
        assert!((lane_sum(&x, |v| v) - sum).abs() < 1e-5);
        let max = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(lane_max(&x), max);
        assert_eq!(lane_max(&[f32::NEG_INFINITY; 20]), f32::NEG_INFINITY);
        assert_eq!(lane_max(&[]), f32::NEG_INFINITY);
    }

    #[test]
    fn layer_norm_and_gelu_follow_their_formulas() {
        let mut x = vec![1.0f32, -2.0, 3.0, 0.5];
        let (gamma, beta) = ([1.0f32, 2.0, 0.5, 1.0], [0.1f32; 4]);
        let orig = x.clone();
        layer_norm_in_place(&mut x, &gamma, Some(&beta), 1e-5);
        let mean = 2.5f32 / 4.0;
        let var = orig.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / 4.0;
        for j in 0..4 {
            let want = (orig[j] - mean) / (var + 1e-5).sqrt() * gamma[j] + 0.1;
            assert!((x[j] - want).abs() < 1e-6);
        }
        // Φ at a few points (erf from tables): gelu(x) = x Φ(x).
        let mut g = vec![-3.0f32, -1.0, 0.0, 0.5, 2.0];
        gelu(&mut g);
        let phi = [0.001_349_9f32, 0.158_655_25, 0.5, 0.691_462_5, 0.977_249_9];
        for ((&got, x), p) in g.iter().zip([-3.0f32, -1.0, 0.0, 0.5, 2.0]).zip(phi) {
            assert!(
                (got - x * p).abs() < 1e-6,
                "gelu({x}) = {got}, want {}",
                x * p
            );
        }
    }

    #[test]
    fn rotation_by_a_quarter_turn_maps_pairs_to_their_perpendicular() {
        // One row, two heads of width 2, angle π/2.
        let mut x = vec![1.0f32, 0.0, 0.0, 2.0];
        rotate_pairs(&mut x, 4, 2, &[0.0, 1.0]);
        assert_eq!(x, vec![0.0, 1.0, -2.0, 0.0]);
    }
}
