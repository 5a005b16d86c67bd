//! Noise schedules β_t and every per-step coefficient derived from them.
//!
//! Follows `gaussian_diffusion.py` of improved-diffusion (Nichol & Dhariwal 2021), which MDM and
//! SemanticBoost (paper §3.1) use unchanged: the cosine schedule ᾱ(t) = cos²((t/T + s)/(1 + s)·π/2)
//! with s = 0.008 and β clipped at 0.999, or the linear schedule scaled to T steps. All arithmetic is
//! f64 on the host, as the reference does in NumPy; tensors only see the final coefficients.

use serde::{Deserialize, Serialize};

use crate::error::{DiffusionError, Result};

/// Largest β the cosine schedule allows (improved-DDPM §3.2: avoids a singularity at t = T).
pub const COSINE_MAX_BETA: f64 = 0.999;
/// Offset s of the cosine schedule (improved-DDPM eq. 17): keeps β_0 from being vanishingly small.
pub const COSINE_OFFSET: f64 = 0.008;
/// β_1 of the linear schedule at T = 1000 (Ho et al. 2020); scaled by 1000/T for other T.
pub const LINEAR_BETA_START: f64 = 1e-4;
/// β_T of the linear schedule at T = 1000; scaled by 1000/T for other T.
pub const LINEAR_BETA_END: f64 = 0.02;
/// Default number of diffusion steps (MDM, SemanticBoost).
pub const DEFAULT_STEPS: usize = 1000;

/// Which β_t curve to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BetaSchedule {
    /// improved-DDPM cosine schedule (MDM's `noise_schedule = "cosine"`, the default).
    #[default]
    Cosine,
    /// DDPM linear schedule, scaled so T ≠ 1000 keeps the same total noise.
    Linear,
}

/// The schedule configuration as it appears in checkpoint `config.toml` files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleConfig {
    /// β curve.
    #[serde(default)]
    pub schedule: BetaSchedule,
    /// Number of diffusion steps T.
    #[serde(default = "default_steps")]
    pub steps: usize,
}

fn default_steps() -> usize {
    DEFAULT_STEPS
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        Self {
            schedule: BetaSchedule::Cosine,
            steps: DEFAULT_STEPS,
        }
    }
}

impl ScheduleConfig {
    /// Builds the β sequence and its derived coefficients.
    pub fn build(&self) -> Result<NoiseSchedule> {
        NoiseSchedule::new(self.schedule, self.steps)
    }
}

/// ᾱ(τ) of the cosine schedule for continuous τ ∈ [0, 1] (improved-DDPM eq. 17, unnormalised:
/// the reference divides consecutive values, so the normalisation by ᾱ(0) cancels).
pub fn cosine_alpha_bar(tau: f64) -> f64 {
    ((tau + COSINE_OFFSET) / (1.0 + COSINE_OFFSET) * std::f64::consts::FRAC_PI_2)
        .cos()
        .powi(2)
}

/// β_t for `steps` steps of `schedule` (`get_named_beta_schedule` of the reference).
pub fn betas(schedule: BetaSchedule, steps: usize) -> Result<Vec<f64>> {
    if steps == 0 {
        return Err(DiffusionError::config(
            "the number of diffusion steps must be ≥ 1",
        ));
    }
    Ok(match schedule {
        BetaSchedule::Cosine => (0..steps)
            .map(|i| {
                let t1 = i as f64 / steps as f64;
                let t2 = (i + 1) as f64 / steps as f64;
                (1.0 - cosine_alpha_bar(t2) / cosine_alpha_bar(t1)).min(COSINE_MAX_BETA)
            })
            .collect(),
        BetaSchedule::Linear => {
            let scale = DEFAULT_STEPS as f64 / steps as f64;
            linspace(scale * LINEAR_BETA_START, scale * LINEAR_BETA_END, steps)
        }
    })
}

/// NumPy's `linspace(start, end, n)` (endpoint included, exact end value).
fn linspace(start: f64, end: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![start];
    }
    let step = (end - start) / (n - 1) as f64;
    (0..n)
        .map(|i| {
            if i == n - 1 {
                end
            } else {
                start + step * i as f64
            }
        })
        .collect()
}

/// A β sequence with every coefficient the forward process, the posterior and the samplers need
/// (the constructor of `GaussianDiffusion` in the reference). Index i is diffusion step i
/// (0 = least noisy).
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSchedule {
    /// β_t.
    pub betas: Vec<f64>,
    /// ᾱ_t = ∏_{s≤t} (1 − β_s).
    pub alphas_cumprod: Vec<f64>,
    /// ᾱ_{t−1}, with ᾱ_{−1} = 1.
    pub alphas_cumprod_prev: Vec<f64>,
    /// √ᾱ_t (q_sample's signal coefficient).
    pub sqrt_alphas_cumprod: Vec<f64>,
    /// √(1 − ᾱ_t) (q_sample's noise coefficient).
    pub sqrt_one_minus_alphas_cumprod: Vec<f64>,
    /// 1/√ᾱ_t.
    pub sqrt_recip_alphas_cumprod: Vec<f64>,
    /// √(1/ᾱ_t − 1).
    pub sqrt_recipm1_alphas_cumprod: Vec<f64>,
    /// Posterior variance β̃_t = β_t (1 − ᾱ_{t−1}) / (1 − ᾱ_t) (the "fixed small" variance).
    pub posterior_variance: Vec<f64>,
    /// log β̃_t with the t = 0 entry (β̃_0 = 0) replaced by β̃_1, as the reference clips it.
    pub posterior_log_variance_clipped: Vec<f64>,
    /// Coefficient of x0 in the posterior mean.
    pub posterior_mean_coef1: Vec<f64>,
    /// Coefficient of x_t in the posterior mean.
    pub posterior_mean_coef2: Vec<f64>,
}

impl NoiseSchedule {
    /// The named schedule with `steps` steps.
    pub fn new(schedule: BetaSchedule, steps: usize) -> Result<Self> {
        Self::from_betas(betas(schedule, steps)?)
    }

    /// Derives every coefficient from an explicit β sequence (also used by respacing).
    pub fn from_betas(betas: Vec<f64>) -> Result<Self> {
        if betas.is_empty() {
            return Err(DiffusionError::config(
                "a noise schedule needs at least one step",
            ));
        }
        if let Some(bad) = betas.iter().find(|b| !(**b > 0.0 && **b <= 1.0)) {
            return Err(DiffusionError::config(format!(
                "every β must lie in (0, 1], found {bad}"
            )));
        }
        let alphas_cumprod: Vec<f64> = betas
            .iter()
            .scan(1.0, |acc, beta| {
                *acc *= 1.0 - beta;
                Some(*acc)
            })
            .collect();
        let alphas_cumprod_prev: Vec<f64> = std::iter::once(1.0)
            .chain(alphas_cumprod[..alphas_cumprod.len() - 1].iter().copied())
            .collect();
        let map = |f: &dyn Fn(usize) -> f64| (0..betas.len()).map(f).collect::<Vec<f64>>();
        let posterior_variance =
            map(&|i| betas[i] * (1.0 - alphas_cumprod_prev[i]) / (1.0 - alphas_cumprod[i]));
        let posterior_log_variance_clipped = clipped_log_variance(&posterior_variance, &betas);
        Ok(Self {
            sqrt_alphas_cumprod: map(&|i| alphas_cumprod[i].sqrt()),
            sqrt_one_minus_alphas_cumprod: map(&|i| (1.0 - alphas_cumprod[i]).sqrt()),
            sqrt_recip_alphas_cumprod: map(&|i| (1.0 / alphas_cumprod[i]).sqrt()),
            sqrt_recipm1_alphas_cumprod: map(&|i| (1.0 / alphas_cumprod[i] - 1.0).sqrt()),
            posterior_mean_coef1: map(&|i| {
                betas[i] * alphas_cumprod_prev[i].sqrt() / (1.0 - alphas_cumprod[i])
            }),
            posterior_mean_coef2: map(&|i| {
                (1.0 - alphas_cumprod_prev[i]) * (1.0 - betas[i]).sqrt() / (1.0 - alphas_cumprod[i])
            }),
            posterior_variance,
            posterior_log_variance_clipped,
            betas,
            alphas_cumprod,
            alphas_cumprod_prev,
        })
    }

    /// Number of steps T.
    pub fn len(&self) -> usize {
        self.betas.len()
    }

    /// Always false: a schedule has at least one step.
    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }
}

/// `log(append(β̃[1], β̃[1:]))`: β̃_0 = 0 would give log 0. A one-step schedule has no β̃_1; its
/// only step is t = 0, where samplers add no noise, so β_0 stands in to keep the value finite.
fn clipped_log_variance(posterior_variance: &[f64], betas: &[f64]) -> Vec<f64> {
    let first = posterior_variance.get(1).copied().unwrap_or(betas[0]);
    std::iter::once(first)
        .chain(posterior_variance[1..].iter().copied())
        .map(f64::ln)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f64 round-off over a 1000-term cumulative product.
    const EXACT: f64 = 1e-12;

    #[test]
    fn cosine_alpha_bar_matches_the_closed_form() {
        for steps in [10, 100, 1000] {
            let schedule = NoiseSchedule::new(BetaSchedule::Cosine, steps).unwrap();
            let norm = cosine_alpha_bar(0.0);
            for t in 0..steps {
                let closed = cosine_alpha_bar((t + 1) as f64 / steps as f64) / norm;
                let beta_clipped = schedule.betas[..=t].contains(&COSINE_MAX_BETA);
                if !beta_clipped {
                    let got = schedule.alphas_cumprod[t];
                    assert!(
                        (got - closed).abs() < EXACT,
                        "T={steps} t={t}: {got} vs {closed}"
                    );
                }
            }
        }
    }

    /// ᾱ_t and β_t of the T = 1000 cosine schedule from improved-diffusion's own formula
    /// (`betas_for_alpha_bar` with `cos((t + 0.008) / 1.008 · π/2)²`, β clipped at 0.999),
    /// evaluated in Python's f64: the offset and the clip are written out here rather than taken
    /// from this module, so a changed constant cannot agree with itself.
    const IMPROVED_DIFFUSION_T1000: [(usize, f64, f64); 7] = [
        (0, 0.999958715775178, 4.128422482196914e-05),
        (1, 0.9999125759273678, 4.614175273665033e-05),
        (249, 0.847012161326905, 0.0013214966366292824),
        (499, 0.4938435904406382, 0.0031458862304780677),
        (749, 0.14427210238573596, 0.007545707742043883),
        (998, 2.4287669070348544e-06, 0.7499993929011166),
        (999, 2.4287669070348567e-09, 0.999),
    ];

    #[test]
    fn cosine_schedule_matches_improved_diffusion_values() {
        let schedule = NoiseSchedule::new(BetaSchedule::Cosine, 1000).unwrap();
        for (t, alpha_bar, beta) in IMPROVED_DIFFUSION_T1000 {
            // Relative: the same f64 operations in another order (a 1000-term product).
            let rel = |got: f64, want: f64| (got - want).abs() / want;
            assert!(
                rel(schedule.alphas_cumprod[t], alpha_bar) < 1e-9,
                "ᾱ[{t}] = {}",
                schedule.alphas_cumprod[t]
            );
            assert!(
                rel(schedule.betas[t], beta) < 1e-9,
                "β[{t}] = {}",
                schedule.betas[t]
            );
        }
    }

    #[test]
    fn cosine_clips_only_the_last_beta_at_t_1000() {
        let betas = betas(BetaSchedule::Cosine, 1000).unwrap();
        assert_eq!(*betas.last().unwrap(), COSINE_MAX_BETA);
        assert!(betas[..999].iter().all(|b| *b < COSINE_MAX_BETA));
        assert!(
            betas.windows(2).all(|w| w[0] <= w[1]),
            "cosine β must be non-decreasing"
        );
    }

    #[test]
    fn linear_betas_are_scaled_to_t() {
        for steps in [50, 1000] {
            let b = betas(BetaSchedule::Linear, steps).unwrap();
            let scale = 1000.0 / steps as f64;
            assert!((b[0] - scale * LINEAR_BETA_START).abs() < EXACT);
            assert!((b[steps - 1] - scale * LINEAR_BETA_END).abs() < EXACT);
            let step = b[1] - b[0];
            assert!(b.windows(2).all(|w| ((w[1] - w[0]) - step).abs() < EXACT));
        }
    }

    #[test]
    fn posterior_matches_its_closed_form() {
        let s = NoiseSchedule::new(BetaSchedule::Cosine, 100).unwrap();
        for t in 1..100 {
            let (ab, abp, beta) = (s.alphas_cumprod[t], s.alphas_cumprod[t - 1], s.betas[t]);
            let var = (1.0 - abp) / (1.0 - ab) * beta;
            assert!((s.posterior_variance[t] - var).abs() < EXACT);
            assert!((s.posterior_log_variance_clipped[t] - var.ln()).abs() < EXACT);
            // μ̃ = √ᾱ_{t−1} β_t/(1−ᾱ_t) x0 + √α_t (1−ᾱ_{t−1})/(1−ᾱ_t) x_t (DDPM eq. 7).
            let c1 = abp.sqrt() * beta / (1.0 - ab);
            let c2 = (1.0 - beta).sqrt() * (1.0 - abp) / (1.0 - ab);
            assert!((s.posterior_mean_coef1[t] - c1).abs() < EXACT);
            assert!((s.posterior_mean_coef2[t] - c2).abs() < EXACT);
        }
        assert_eq!(s.posterior_variance[0], 0.0);
        assert_eq!(
            s.posterior_log_variance_clipped[0],
            s.posterior_variance[1].ln()
        );
        // At t = 0 the posterior mean is x0 itself.
        assert!((s.posterior_mean_coef1[0] - 1.0).abs() < EXACT);
        assert_eq!(s.posterior_mean_coef2[0], 0.0);
    }

    #[test]
    fn rejects_bad_schedules() {
        semboost_motion::assert_err!(NoiseSchedule::new(BetaSchedule::Cosine, 0), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("the number of diffusion steps must be ≥ 1"));
        semboost_motion::assert_err!(NoiseSchedule::from_betas(vec![0.1, 0.0]), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("every β must lie in (0, 1], found 0"));
        semboost_motion::assert_err!(NoiseSchedule::from_betas(vec![0.1, f64::NAN]), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("every β must lie in (0, 1], found NaN"));
        semboost_motion::assert_err!(NoiseSchedule::from_betas(vec![1.5]), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("every β must lie in (0, 1], found 1.5"));
    }

    #[test]
    fn one_step_schedule_is_finite() {
        let s = NoiseSchedule::from_betas(vec![0.5]).unwrap();
        assert!(s.posterior_log_variance_clipped[0].is_finite());
    }

    #[test]
    fn config_rejects_unknown_keys() {
        let err = serde_json::from_str::<ScheduleConfig>(r#"{"schedule":"cosine","stepz":5}"#)
            .unwrap_err();
        assert!(err.to_string().contains("stepz"), "{err}");
    }
}
