//! Samplers against closed forms, with tiny stand-in denoisers.

mod common;

use std::ops::ControlFlow;

use burn::tensor::Tensor;
use common::{max_abs_diff, text_condition, to_vec, OracleDenoiser, ToyDenoiserConfig};
use semboost_diffusion::{
    BetaSchedule, DiffusionError, GuidedDenoiser, NoiseSchedule, Respacing, Sampler, SamplerConfig,
    SamplerKind, SeededRng,
};

/// f32 round-off accumulated over a few dozen sampler steps on O(1) values.
const F32_CHAIN_TOLERANCE: f32 = 1e-4;
/// f32 round-off of one guided combination u + s(c − u).
const F32_STEP_TOLERANCE: f32 = 1e-5;
/// f32 round-off of one DDIM step on O(1) values: ε recovered from x_t (a product and a
/// division by √(1/ᾱ − 1) ≈ 1 at this step), then two products and a sum — a few ulp of
/// values ≤ 4, far below the 1e-3-sized change an off-by-one ᾱ_{t−1} makes.
const F32_DDIM_STEP_TOLERANCE: f32 = 4e-6;

fn cosine(steps: usize) -> NoiseSchedule {
    NoiseSchedule::new(BetaSchedule::Cosine, steps).unwrap()
}

fn keep_going() -> impl FnMut(semboost_diffusion::SampleProgress) -> ControlFlow<()> {
    |_| ControlFlow::Continue(())
}

fn sampler(
    kind: SamplerKind,
    eta: f64,
    respacing: Respacing,
    guidance: Option<f32>,
    seed: u64,
) -> Sampler {
    let config = SamplerConfig {
        kind,
        eta,
        respacing,
        guidance_scale: guidance,
        clip_denoised: false,
        seed,
    };
    Sampler::new(&cosine(1000), config).unwrap()
}

#[test]
fn ddim_eta_zero_is_deterministic_given_x_t() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(5).init(&device);
    let text = text_condition(2, &device);
    let s = sampler(SamplerKind::Ddim, 0.0, Respacing::Steps(20), Some(2.5), 0);
    let x_end = SeededRng::new(9).normal([2, 6, 5], &device);
    // Different per-step random streams must not matter when η = 0.
    let a = s
        .sample_from(
            &model,
            &text,
            x_end.clone(),
            None,
            &mut SeededRng::new(1),
            &mut keep_going(),
        )
        .unwrap();
    let b = s
        .sample_from(
            &model,
            &text,
            x_end,
            None,
            &mut SeededRng::new(2),
            &mut keep_going(),
        )
        .unwrap();
    assert_eq!(to_vec(a), to_vec(b));
}

#[test]
fn stochastic_samplers_depend_on_the_noise_stream() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(5).init(&device);
    let text = text_condition(1, &device);
    let x_end = SeededRng::new(9).normal([1, 4, 5], &device);
    for s in [
        sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(10), None, 0),
        sampler(SamplerKind::Ddim, 1.0, Respacing::Steps(10), None, 0),
    ] {
        let a = s.sample_from(
            &model,
            &text,
            x_end.clone(),
            None,
            &mut SeededRng::new(1),
            &mut keep_going(),
        );
        let b = s.sample_from(
            &model,
            &text,
            x_end.clone(),
            None,
            &mut SeededRng::new(2),
            &mut keep_going(),
        );
        assert_ne!(to_vec(a.unwrap()), to_vec(b.unwrap()));
    }
}

#[test]
fn same_seed_gives_identical_samples() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(7).init(&device);
    let text = text_condition(2, &device);
    let s = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(50), Some(2.5), 42);
    let a = s.sample(&model, &text, 8, None, &mut keep_going()).unwrap();
    let b = s.sample(&model, &text, 8, None, &mut keep_going()).unwrap();
    assert_eq!(to_vec(a.clone()), to_vec(b));
    let other = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(50), Some(2.5), 43);
    let c = other
        .sample(&model, &text, 8, None, &mut keep_going())
        .unwrap();
    assert_ne!(to_vec(a), to_vec(c));
}

#[test]
fn guidance_at_one_equals_the_conditional_and_at_zero_the_unconditional() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(5).init(&device);
    let text = text_condition(3, &device);
    let x = SeededRng::new(4).normal([3, 6, 5], &device);
    let cond = GuidedDenoiser::new(&model, &text, None, None)
        .unwrap()
        .predict_x0(x.clone(), 321);
    let s1 = GuidedDenoiser::new(&model, &text, Some(1.0), None)
        .unwrap()
        .predict_x0(x.clone(), 321);
    assert!(max_abs_diff(cond.clone(), s1) < F32_STEP_TOLERANCE);

    // s = 0 gives the unconditional half; compare with a direct dropped-condition forward.
    let s0 = GuidedDenoiser::new(&model, &text, Some(0.0), None)
        .unwrap()
        .predict_x0(x.clone(), 321);
    use semboost_model::Denoiser;
    let t = Tensor::<1, burn::tensor::Int>::from_data([321i64, 321, 321], &device);
    let drop = Tensor::<1, burn::tensor::Bool>::from_data([true, true, true], &device);
    let uncond = model.denoise(x, t, &text, drop, None);
    assert!(max_abs_diff(s0, uncond.clone()) < F32_STEP_TOLERANCE);
    // And the guided value is u + s(c − u) for another s.
    let s25 = GuidedDenoiser::new(&model, &text, Some(2.5), None)
        .unwrap()
        .predict_x0(SeededRng::new(4).normal([3, 6, 5], &device), 321);
    let want = uncond.clone() + (cond - uncond).mul_scalar(2.5);
    assert!(max_abs_diff(s25, want) < F32_STEP_TOLERANCE);
}

#[test]
fn guided_full_sampling_at_scale_one_matches_unguided() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(5).init(&device);
    let text = text_condition(2, &device);
    let unguided = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(20), None, 3);
    let guided = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(20), Some(1.0), 3);
    let a = unguided
        .sample(&model, &text, 6, None, &mut keep_going())
        .unwrap();
    let b = guided
        .sample(&model, &text, 6, None, &mut keep_going())
        .unwrap();
    assert!(max_abs_diff(a, b) < F32_CHAIN_TOLERANCE);
}

#[test]
fn an_exact_x0_oracle_is_recovered_by_every_sampler() {
    // With the true x0 the reverse process ends exactly at x0 (posterior coef1 = 1, coef2 = 0 at
    // t = 0; DDIM's ᾱ_{−1} = 1).
    let device = semboost_model::test_device();
    let x0 = SeededRng::new(8).normal([2, 5, 3], &device);
    let oracle = OracleDenoiser { x0: x0.clone() };
    let text = text_condition(2, &device);
    for s in [
        sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(10), Some(2.5), 1),
        sampler(SamplerKind::Ddim, 0.0, Respacing::Steps(10), None, 1),
        sampler(SamplerKind::Ddim, 0.5, Respacing::DdimStride(50), None, 1),
    ] {
        let out = s
            .sample(&oracle, &text, 5, None, &mut keep_going())
            .unwrap();
        assert!(max_abs_diff(out, x0.clone()) < F32_CHAIN_TOLERANCE);
    }
}

#[test]
fn one_ddpm_step_is_the_posterior_mean_plus_scaled_noise() {
    let device = semboost_model::test_device();
    let x0 = SeededRng::new(8).normal([1, 4, 3], &device);
    let x_t = SeededRng::new(9).normal([1, 4, 3], &device);
    let oracle = OracleDenoiser { x0: x0.clone() };
    let text = text_condition(1, &device);
    let s = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(50), None, 0);
    let guided = GuidedDenoiser::new(&oracle, &text, None, None).unwrap();
    let i = 30;
    let mut rng = SeededRng::new(5);
    let got = s.step(&guided, x_t.clone(), i, &mut rng);
    let z = SeededRng::new(5).normal([1, 4, 3], &device);
    let sch = &s.schedule().schedule;
    let want = x0.mul_scalar(sch.posterior_mean_coef1[i] as f32)
        + x_t.mul_scalar(sch.posterior_mean_coef2[i] as f32)
        + z.mul_scalar((sch.posterior_variance[i]).sqrt() as f32);
    assert!(max_abs_diff(got, want) < F32_STEP_TOLERANCE);
}

#[test]
fn one_ddim_step_matches_its_closed_form() {
    let device = semboost_model::test_device();
    let x0 = SeededRng::new(8).normal([1, 4, 3], &device);
    let eps = SeededRng::new(9).normal([1, 4, 3], &device);
    let s = sampler(SamplerKind::Ddim, 0.0, Respacing::Steps(20), None, 0);
    let sch = &s.schedule().schedule;
    let i = 12;
    // x_t built from x0 and ε: DDIM(η=0) must move to √ᾱ_{t−1} x0 + √(1−ᾱ_{t−1}) ε.
    let x_t = x0.clone().mul_scalar(sch.sqrt_alphas_cumprod[i] as f32)
        + eps
            .clone()
            .mul_scalar(sch.sqrt_one_minus_alphas_cumprod[i] as f32);
    let oracle = OracleDenoiser { x0: x0.clone() };
    let text = text_condition(1, &device);
    let guided = GuidedDenoiser::new(&oracle, &text, None, None).unwrap();
    let got = s.step(&guided, x_t, i, &mut SeededRng::new(0));
    let ab_prev = sch.alphas_cumprod_prev[i];
    let want = x0.mul_scalar(ab_prev.sqrt() as f32) + eps.mul_scalar((1.0 - ab_prev).sqrt() as f32);
    assert!(max_abs_diff(got, want) < F32_DDIM_STEP_TOLERANCE);
}

#[test]
fn respaced_sampling_runs_at_every_step_count_and_reports_progress() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(4).init(&device);
    let text = text_condition(1, &device);
    for steps in [1000, 100, 50, 20, 10] {
        let s = sampler(
            SamplerKind::Ddpm,
            0.0,
            Respacing::Steps(steps),
            Some(2.5),
            0,
        );
        let mut seen = Vec::new();
        let out = s
            .sample(&model, &text, 3, None, &mut |p| {
                seen.push((p.done, p.timestep));
                ControlFlow::Continue(())
            })
            .unwrap();
        assert_eq!(out.dims(), [1, 3, 4]);
        assert!(to_vec(out).iter().all(|v| v.is_finite()));
        assert_eq!(seen.len(), steps);
        assert_eq!(seen.first().unwrap(), &(1, 999));
        assert_eq!(seen.last().unwrap(), &(steps, 0));
    }
}

#[test]
fn progress_can_cancel() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(4).init(&device);
    let text = text_condition(1, &device);
    let s = sampler(SamplerKind::Ddim, 0.0, Respacing::Steps(10), None, 0);
    let err = s
        .sample(&model, &text, 3, None, &mut |p| {
            if p.done == 3 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap_err();
    assert!(matches!(err, DiffusionError::Cancelled { step: 3 }));
}

#[test]
fn rejects_bad_inputs() {
    let device = semboost_model::test_device();
    let model = ToyDenoiserConfig::new(4).with_max_frames(8).init(&device);
    let text = text_condition(2, &device);
    let s = sampler(SamplerKind::Ddpm, 0.0, Respacing::Steps(10), None, 0);
    semboost_motion::assert_err!(s.sample(&model, &text, 9, None, &mut keep_going()), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("9 frames requested but the model accepts at most"));
    semboost_motion::assert_err!(
        s.sample(&model, &text, 0, None, &mut keep_going()),
        Err(semboost_diffusion::DiffusionError::Shape { .. })
    );
    let wrong_batch = SeededRng::new(0).normal([3, 4, 4], &device);
    semboost_motion::assert_err!(
        s.sample_from(
            &model,
            &text,
            wrong_batch,
            None,
            &mut SeededRng::new(0),
            &mut keep_going(),
        ),
        Err(semboost_diffusion::DiffusionError::Shape { .. })
    );
    let bad = SamplerConfig {
        eta: -1.0,
        ..SamplerConfig::default()
    };
    semboost_motion::assert_err!(Sampler::new(&cosine(10), bad), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("DDIM η must be ≥ 0, got -1"));
    let too_many = SamplerConfig {
        respacing: Respacing::Steps(11),
        ..SamplerConfig::default()
    };
    semboost_motion::assert_err!(Sampler::new(&cosine(10), too_many), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("cannot divide a section of 10 steps into 11"));
    semboost_motion::assert_err!(GuidedDenoiser::new(&model, &text, Some(f32::NAN), None), Err(semboost_diffusion::DiffusionError::InvalidConfig(m)) if m.contains("guidance scale must be finite, got NaN"));
}
