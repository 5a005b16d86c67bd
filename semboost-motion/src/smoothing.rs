//! Gaussian smoothing of the facing direction: `scipy.ndimage.gaussian_filter1d(x, sigma,
//! axis=0, mode="nearest")` with scipy's default `truncate = 4.0`, as used by the HumanML3D IK
//! (`smooth_forward=True`, sigma 20).

use glam::DVec3;

/// scipy's default kernel extent in standard deviations.
const TRUNCATE: f64 = 4.0;

/// Normalised kernel weights for offsets `−r..=r`, `r = int(truncate·sigma + 0.5)`.
pub fn gaussian_kernel(sigma: f64) -> Vec<f64> {
    let radius = (TRUNCATE * sigma + 0.5) as i64;
    let weights: Vec<f64> = (-radius..=radius)
        .map(|x| (-0.5 / (sigma * sigma) * (x * x) as f64).exp())
        .collect();
    let sum: f64 = weights.iter().sum();
    weights.into_iter().map(|w| w / sum).collect()
}

/// Smooths a sequence of vectors along time with edge samples repeated ("nearest").
pub fn gaussian_filter1d_nearest(signal: &[DVec3], sigma: f64) -> Vec<DVec3> {
    gaussian_filter1d_with_kernel(signal, &gaussian_kernel(sigma))
}

/// [`gaussian_filter1d_nearest`] with a precomputed [`gaussian_kernel`].
pub fn gaussian_filter1d_with_kernel(signal: &[DVec3], kernel: &[f64]) -> Vec<DVec3> {
    let mut padded = Vec::new();
    let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::new());
    for (c, o) in out.iter_mut().enumerate() {
        let channel: Vec<f64> = signal.iter().map(|v| v[c]).collect();
        gaussian_filter1d_channel(&channel, kernel, &mut padded, o);
    }
    (0..signal.len())
        .map(|i| DVec3::new(out[0][i], out[1][i], out[2][i]))
        .collect()
}

/// One channel of [`gaussian_filter1d_with_kernel`] into `out` (resized to the signal's
/// length); `padded` is scratch space. An all-zero channel (the y of a facing direction) is
/// answered with zeros without the convolution.
pub fn gaussian_filter1d_channel(
    signal: &[f64],
    kernel: &[f64],
    padded: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    let n = signal.len();
    out.clear();
    if n == 0 || signal.iter().all(|&x| x == 0.0) {
        out.resize(n, 0.0);
        return;
    }
    let radius = kernel.len() / 2;
    // Edge-replicated ("nearest") copy, then straight dot products (vectorisable). The kernel
    // is symmetric, so each pair of taps at ±j shares one multiplication.
    padded.clear();
    padded.extend((0..n + 2 * radius).map(|i| signal[i.saturating_sub(radius).min(n - 1)]));
    if !kernel.iter().eq(kernel.iter().rev()) {
        out.resize(n, 0.0);
        for (k, &w) in kernel.iter().enumerate() {
            for (o, &x) in out.iter_mut().zip(&padded[k..k + n]) {
                *o += w * x;
            }
        }
        return;
    }
    let centre = &padded[radius..radius + n];
    out.extend(centre.iter().map(|&x| kernel[radius] * x));
    for j in 1..=radius {
        let (before, after) = (&padded[radius - j..][..n], &padded[radius + j..][..n]);
        let w = kernel[radius + j];
        for ((o, &a), &b) in out.iter_mut().zip(before).zip(after) {
            *o += w * (a + b);
        }
    }
}

/// Per-channel version for plain scalar signals.
pub fn gaussian_filter1d_scalar(signal: &[f64], sigma: f64) -> Vec<f64> {
    let as_vec: Vec<DVec3> = signal.iter().map(|&v| DVec3::new(v, 0.0, 0.0)).collect();
    gaussian_filter1d_nearest(&as_vec, sigma)
        .into_iter()
        .map(|v| v.x)
        .collect()
}

/// [`gaussian_filter1d_scalar`] of an `f32` curve (edges repeated), computed in `f64`.
pub fn smooth_f32(values: &[f32], sigma: f32) -> Vec<f32> {
    let v: Vec<f64> = values.iter().map(|&x| x as f64).collect();
    gaussian_filter1d_scalar(&v, sigma as f64)
        .into_iter()
        .map(|x| x as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised_with_scipy_radius() {
        let k = gaussian_kernel(20.0);
        assert_eq!(k.len(), 161);
        assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn kernel_is_symmetric() {
        // gaussian_filter1d_channel pairs the taps at ±j.
        let k = gaussian_kernel(20.0);
        assert!(k.iter().eq(k.iter().rev()));
    }

    /// The paired-tap convolution equals the plain one (any kernel, edges replicated).
    #[test]
    fn paired_taps_match_direct_convolution() {
        let signal: Vec<f64> = (0..57)
            .map(|i| (i as f64 * 0.37).sin() + 0.01 * i as f64)
            .collect();
        for sigma in [0.7, 3.0, 20.0] {
            let kernel = gaussian_kernel(sigma);
            let r = kernel.len() / 2;
            let direct: Vec<f64> = (0..signal.len())
                .map(|i| {
                    (0..kernel.len())
                        .map(|k| {
                            let j = (i + k).saturating_sub(r).min(signal.len() - 1);
                            kernel[k] * signal[j]
                        })
                        .sum()
                })
                .collect();
            let (mut padded, mut out) = (Vec::new(), Vec::new());
            gaussian_filter1d_channel(&signal, &kernel, &mut padded, &mut out);
            for (a, b) in out.iter().zip(&direct) {
                assert!((a - b).abs() < 1e-12, "sigma {sigma}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn constant_signal_is_unchanged() {
        let s = vec![DVec3::new(1.0, 2.0, 3.0); 7];
        for v in gaussian_filter1d_nearest(&s, 20.0) {
            assert!((v - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
        }
    }
}
