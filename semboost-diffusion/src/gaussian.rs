//! The Gaussian diffusion process on motion tensors: forward noising `q_sample`, the posterior
//! q(x_{t−1} | x_t, x0) and the ε ⇄ x0 conversion, as `GaussianDiffusion` in improved-diffusion's
//! `gaussian_diffusion.py` (SemanticBoost paper §3.1, MDM §3).
//!
//! Motions are `(B, N, F)`. Coefficients come from a [`NoiseSchedule`]: per-sample timesteps
//! (training) are gathered on the host into a `(B, 1, 1)` tensor, a shared timestep (sampling)
//! becomes a scalar multiply.

use burn::tensor::{Device, Tensor, TensorData};

use crate::schedule::NoiseSchedule;

/// Per-sample coefficient `table[t_b]` as a `(B, 1, 1)` tensor that broadcasts over (N, F).
pub(crate) fn gather(table: &[f64], timesteps: &[usize], device: &Device) -> Tensor<3> {
    let values: Vec<f32> = timesteps.iter().map(|t| table[*t] as f32).collect();
    Tensor::from_data(TensorData::new(values, [timesteps.len(), 1, 1]), device)
}

/// The forward process x_t = √ᾱ_t x0 + √(1−ᾱ_t) ε with per-sample t.
///
/// # Shapes
/// - `x0`, `noise`: `(B, N, F)`; `timesteps`: B indices into `schedule`
/// - output: `(B, N, F)`
pub fn q_sample(
    schedule: &NoiseSchedule,
    x0: Tensor<3>,
    timesteps: &[usize],
    noise: Tensor<3>,
) -> Tensor<3> {
    let device = x0.device();
    let signal = gather(&schedule.sqrt_alphas_cumprod, timesteps, &device);
    let noise_scale = gather(&schedule.sqrt_one_minus_alphas_cumprod, timesteps, &device);
    x0 * signal + noise * noise_scale
}

/// Mean of q(x_{t−1} | x_t, x0) at one shared step t.
///
/// # Shapes
/// - `x0`, `x_t`: `(B, N, F)`; output `(B, N, F)`
pub fn posterior_mean(
    schedule: &NoiseSchedule,
    x0: Tensor<3>,
    x_t: Tensor<3>,
    t: usize,
) -> Tensor<3> {
    x0.mul_scalar(schedule.posterior_mean_coef1[t] as f32)
        + x_t.mul_scalar(schedule.posterior_mean_coef2[t] as f32)
}

/// ε implied by a predicted x0 at shared step t: (x_t/√ᾱ_t − x0) / √(1/ᾱ_t − 1)
/// (`_predict_eps_from_xstart`).
///
/// # Shapes
/// - `x_t`, `x0`: `(B, N, F)`; output `(B, N, F)`
pub fn eps_from_x0(schedule: &NoiseSchedule, x_t: Tensor<3>, x0: Tensor<3>, t: usize) -> Tensor<3> {
    (x_t.mul_scalar(schedule.sqrt_recip_alphas_cumprod[t] as f32) - x0)
        .div_scalar(schedule.sqrt_recipm1_alphas_cumprod[t] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::SeededRng;
    use crate::schedule::BetaSchedule;

    /// f32 round-off of dividing by √(1/ᾱ − 1), which is small near t = 0.
    const INVERSE_TOLERANCE: f32 = 1e-3;

    fn host(t: Tensor<3>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn q_sample_is_the_forward_process_element_by_element() {
        let device = semboost_model::test_device();
        let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 1000).unwrap();
        let mut rng = SeededRng::new(11);
        // One timestep per sample, the edges included: the gather must pick each sample's own.
        let timesteps = [0usize, 250, 500, 999];
        let shape = [timesteps.len(), 30, 20];
        let x0 = rng.normal(shape, &device);
        let noise = rng.normal(shape, &device);
        let x_t = host(q_sample(&schedule, x0.clone(), &timesteps, noise.clone()));
        let (x0, noise) = (host(x0), host(noise));
        let per_sample = x_t.len() / timesteps.len();
        let expected = |t: usize, i: usize| {
            schedule.sqrt_alphas_cumprod[t] * f64::from(x0[i])
                + schedule.sqrt_one_minus_alphas_cumprod[t] * f64::from(noise[i])
        };
        let mut off_by_one_fails = [false; 4];
        for (i, &got) in x_t.iter().enumerate() {
            let t = timesteps[i / per_sample];
            let want = expected(t, i);
            // Two coefficients rounded to f32, two products and a sum: ≤ 3 half-ulps of the
            // larger term each.
            let scale = (schedule.sqrt_alphas_cumprod[t] * f64::from(x0[i])).abs()
                + (schedule.sqrt_one_minus_alphas_cumprod[t] * f64::from(noise[i])).abs();
            let tolerance = 3.0 * f64::from(f32::EPSILON) * scale;
            assert!(
                (f64::from(got) - want).abs() <= tolerance,
                "sample {} (t={t}), element {i}: {got} vs {want}",
                i / per_sample
            );
            // The tolerance is tight enough that the neighbouring timestep's coefficients
            // would fail it (so an off-by-one in the gather cannot pass).
            let neighbour = if t == 0 { 1 } else { t - 1 };
            off_by_one_fails[i / per_sample] |= (expected(neighbour, i) - want).abs() > tolerance;
        }
        assert_eq!(off_by_one_fails, [true; 4]);
    }

    #[test]
    fn eps_from_x0_inverts_q_sample() {
        let device = semboost_model::test_device();
        let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
        let mut rng = SeededRng::new(5);
        let x0 = rng.normal([1, 4, 3], &device);
        let eps = rng.normal([1, 4, 3], &device);
        for t in [1usize, 50, 98] {
            let x_t = q_sample(&schedule, x0.clone(), &[t], eps.clone());
            let back = eps_from_x0(&schedule, x_t, x0.clone(), t);
            let err = (back - eps.clone()).abs().max().into_scalar::<f32>();
            assert!(err < INVERSE_TOLERANCE, "t={t}: {err}");
        }
    }
}
