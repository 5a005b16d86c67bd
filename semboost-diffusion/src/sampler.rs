//! Reverse-process samplers over any [`Denoiser`]: ancestral DDPM with the fixed-small variance
//! (`p_sample_loop`) and DDIM with η (`ddim_sample_loop`), both at any respaced step count, with
//! optional classifier-free guidance (improved-diffusion's `gaussian_diffusion.py`, as used by
//! MDM and SemanticBoost §3.1 for generation).
//!
//! The model predicts x0 (SemanticBoost §3.2); the sampler turns it into x_{t−1}.

use std::ops::ControlFlow;

use burn::tensor::{Bool, Tensor};
use semboost_model::{Denoiser, TextCondition};
use serde::{Deserialize, Serialize};

use crate::constraint::X0Constraint;
use crate::error::{DiffusionError, Result};
use crate::gaussian::{eps_from_x0, posterior_mean};
use crate::guidance::{guidance_problem, GuidedDenoiser};
use crate::noise::SeededRng;
use crate::respace::{Respacing, SpacedSchedule};
use crate::schedule::NoiseSchedule;

/// Which reverse process to run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Ancestral sampling from the posterior with variance β̃_t (MDM's default).
    #[default]
    Ddpm,
    /// DDIM (Song et al. 2021); η = 0 is deterministic given x_T, η = 1 matches DDPM's variance.
    Ddim,
}

/// How to sample; serialisable so the CLI can read it from TOML.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerConfig {
    /// DDPM or DDIM.
    #[serde(default)]
    pub kind: SamplerKind,
    /// DDIM's η (ignored by DDPM).
    #[serde(default)]
    pub eta: f64,
    /// Which of the T training steps to visit.
    #[serde(default)]
    pub respacing: Respacing,
    /// Classifier-free guidance scale s; `None` runs the conditional model alone.
    #[serde(default)]
    pub guidance_scale: Option<f32>,
    /// Clamp x̂0 to [−1, 1] at every step (improved-diffusion's `clip_denoised`). Off for motion:
    /// normalised features are not bounded.
    #[serde(default)]
    pub clip_denoised: bool,
    /// Seed of x_T and of the per-step noise.
    #[serde(default)]
    pub seed: u64,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            kind: SamplerKind::Ddpm,
            eta: 0.0,
            respacing: Respacing::Full,
            guidance_scale: None,
            clip_denoised: false,
            seed: 0,
        }
    }
}

/// Progress report after each denoising step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleProgress {
    /// Steps done so far (1..=total).
    pub done: usize,
    /// Total number of steps.
    pub total: usize,
    /// The original (model) timestep just processed.
    pub timestep: usize,
}

/// A sampler bound to a (possibly respaced) schedule.
#[derive(Clone, Debug)]
pub struct Sampler {
    spaced: SpacedSchedule,
    config: SamplerConfig,
}

impl Sampler {
    /// Respaces `base` as `config` asks and validates the settings.
    pub fn new(base: &NoiseSchedule, config: SamplerConfig) -> Result<Self> {
        if !(config.eta.is_finite() && config.eta >= 0.0) {
            return Err(DiffusionError::config(format!(
                "DDIM η must be ≥ 0, got {}",
                config.eta
            )));
        }
        if let Some(scale) = config.guidance_scale {
            if let Some(problem) = guidance_problem(scale) {
                return Err(DiffusionError::config(format!("guidance scale {problem}")));
            }
        }
        let spaced = match config.respacing {
            Respacing::Full => SpacedSchedule::identity(base),
            ref r => SpacedSchedule::new(base, r)?,
        };
        Ok(Self { spaced, config })
    }

    /// The respaced schedule this sampler walks.
    pub fn schedule(&self) -> &SpacedSchedule {
        &self.spaced
    }

    /// The settings.
    pub fn config(&self) -> &SamplerConfig {
        &self.config
    }

    /// Number of denoising steps (= model forwards, each of batch 2B when guided).
    pub fn num_steps(&self) -> usize {
        self.spaced.len()
    }

    /// Generates B motions of `frames` frames for the B rows of `text`, seeded by
    /// `config.seed`. The caller encodes the text once; this builds the guided condition once.
    ///
    /// `progress` is called after every step; returning `ControlFlow::Break` stops with
    /// [`DiffusionError::Cancelled`].
    ///
    /// # Shapes
    /// - `text`: batch B; `frame_mask`: optional `(B, frames)`, `true` at valid frames
    /// - output: `(B, frames, F)` with F = `model.feature_dim()`
    pub fn sample<M: Denoiser + ?Sized>(
        &self,
        model: &M,
        text: &TextCondition,
        frames: usize,
        frame_mask: Option<Tensor<2, Bool>>,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Tensor<3>> {
        let [batch, _] = text.sentence.dims();
        let device = text.sentence.device();
        let mut rng = SeededRng::new(self.config.seed);
        let x_end = rng.normal([batch, frames, model.feature_dim()], &device);
        self.sample_from(model, text, x_end, frame_mask, &mut rng, progress)
    }

    /// Like [`Sampler::sample`], from a given x_T and random stream.
    ///
    /// # Shapes
    /// - `x_end`: `(B, N, F)` = x_T; output `(B, N, F)`
    pub fn sample_from<M: Denoiser + ?Sized>(
        &self,
        model: &M,
        text: &TextCondition,
        x_end: Tensor<3>,
        frame_mask: Option<Tensor<2, Bool>>,
        rng: &mut SeededRng,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Tensor<3>> {
        check_motion(model, &x_end, text)?;
        let guided = GuidedDenoiser::new(model, text, self.config.guidance_scale, frame_mask)?;
        self.sample_loop(&guided, x_end, rng, None, &mut |x| x, progress)
    }

    /// The reverse loop from x_T with the two hooks long motions, editing and control need:
    /// `constraint` is imposed on x̂0 at every step (MDM's `inpainting_mask`, a root path:
    /// [`crate::constraint`]), and `after_step`
    /// rewrites each x_{t−1} (DoubleTake's handshake blend, done after every `p_sample` in the
    /// reference's `p_sample_loop(unfolding_handshake=…)`). With neither it is [`Sampler::sample_from`].
    ///
    /// # Shapes
    /// - `x_end`: `(B, N, F)` with B = `guided.batch()`; output `(B, N, F)`
    pub fn sample_loop<M: Denoiser + ?Sized>(
        &self,
        guided: &GuidedDenoiser<'_, M>,
        x_end: Tensor<3>,
        rng: &mut SeededRng,
        constraint: Option<&dyn X0Constraint>,
        after_step: &mut dyn FnMut(Tensor<3>) -> Tensor<3>,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Tensor<3>> {
        check_batch(guided, &x_end, constraint)?;
        let total = self.num_steps();
        let mut x = x_end;
        for (done, i) in (0..total).rev().enumerate() {
            x = after_step(self.step_with(guided, x, i, rng, constraint)?);
            let report = SampleProgress {
                done: done + 1,
                total,
                timestep: self.spaced.timestep_map[i],
            };
            if progress(report).is_break() {
                return Err(DiffusionError::Cancelled { step: done + 1 });
            }
        }
        Ok(x)
    }

    /// One reverse step x_i → x_{i−1} at respaced index `i` (x_{−1} is the sample).
    ///
    /// # Shapes
    /// - `x_t`: `(B, N, F)`; output `(B, N, F)`
    pub fn step<M: Denoiser + ?Sized>(
        &self,
        guided: &GuidedDenoiser<'_, M>,
        x_t: Tensor<3>,
        i: usize,
        rng: &mut SeededRng,
    ) -> Tensor<3> {
        let x0 = guided.predict_x0(x_t.clone(), self.spaced.timestep_map[i]);
        self.update(x_t, x0, i, rng)
    }

    /// [`Sampler::step`] with `constraint` imposed on x̂0 before the update (MDM's
    /// `p_mean_variance`: the model output is replaced where the inpainting mask is set).
    ///
    /// # Shapes
    /// - `x_t`: `(B, N, F)`; output `(B, N, F)`
    pub fn step_with<M: Denoiser + ?Sized>(
        &self,
        guided: &GuidedDenoiser<'_, M>,
        x_t: Tensor<3>,
        i: usize,
        rng: &mut SeededRng,
        constraint: Option<&dyn X0Constraint>,
    ) -> Result<Tensor<3>> {
        let model_x0 = guided.predict_x0(x_t.clone(), self.spaced.timestep_map[i]);
        let Some(constraint) = constraint else {
            return Ok(self.update(x_t, model_x0, i, rng));
        };
        let x0 = constraint.impose(model_x0.clone())?;
        match (self.config.kind, constraint.propagates()) {
            (SamplerKind::Ddim, true) => {
                Ok(self.ddim_step(x_t, self.clipped(x0), self.clipped(model_x0), i, rng))
            }
            _ => Ok(self.update(x_t, x0, i, rng)),
        }
    }

    /// x_i → x_{i−1} from x̂0 (clamped when `clip_denoised`).
    fn update(&self, x_t: Tensor<3>, x0: Tensor<3>, i: usize, rng: &mut SeededRng) -> Tensor<3> {
        let x0 = self.clipped(x0);
        match self.config.kind {
            SamplerKind::Ddpm => self.ddpm_step(x_t, x0, i, rng),
            SamplerKind::Ddim => self.ddim_step(x_t, x0.clone(), x0, i, rng),
        }
    }

    fn clipped(&self, x0: Tensor<3>) -> Tensor<3> {
        if self.config.clip_denoised {
            x0.clamp(-1.0, 1.0)
        } else {
            x0
        }
    }

    /// `p_sample`: posterior mean plus √β̃ noise, no noise at i = 0.
    fn ddpm_step(&self, x_t: Tensor<3>, x0: Tensor<3>, i: usize, rng: &mut SeededRng) -> Tensor<3> {
        let s = &self.spaced.schedule;
        let device = x_t.device();
        let mean = posterior_mean(s, x0, x_t, i);
        if i == 0 {
            return mean;
        }
        let std = (0.5 * s.posterior_log_variance_clipped[i]).exp() as f32;
        let noise = rng.normal(mean.dims(), &device);
        mean + noise.mul_scalar(std)
    }

    /// `ddim_sample`: x_{t−1} = √ᾱ_{t−1} x0 + √(1 − ᾱ_{t−1} − σ²) ε + σ z.
    ///
    /// ε comes from x_t and `eps_x0`: x0 itself, or, for a constraint that
    /// [propagates](X0Constraint::propagates), the model's own x̂0 before it, so the constraint's
    /// change of x̂0 reaches x_{t−1} in full.
    fn ddim_step(
        &self,
        x_t: Tensor<3>,
        x0: Tensor<3>,
        eps_x0: Tensor<3>,
        i: usize,
        rng: &mut SeededRng,
    ) -> Tensor<3> {
        let s = &self.spaced.schedule;
        let device = x_t.device();
        let eps = eps_from_x0(s, x_t, eps_x0, i);
        let (ab, ab_prev) = (s.alphas_cumprod[i], s.alphas_cumprod_prev[i]);
        let sigma =
            self.config.eta * ((1.0 - ab_prev) / (1.0 - ab)).sqrt() * (1.0 - ab / ab_prev).sqrt();
        let direction = (1.0 - ab_prev - sigma * sigma).max(0.0).sqrt();
        let mean = x0.mul_scalar(ab_prev.sqrt() as f32) + eps.mul_scalar(direction as f32);
        if i == 0 || sigma == 0.0 {
            return mean;
        }
        let noise = rng.normal(mean.dims(), &device);
        mean + noise.mul_scalar(sigma as f32)
    }
}

fn check_motion<M: Denoiser + ?Sized>(
    model: &M,
    x: &Tensor<3>,
    text: &TextCondition,
) -> Result<()> {
    let [batch, frames, features] = x.dims();
    let text_batch = text.sentence.dims()[0];
    if batch != text_batch || features != model.feature_dim() || frames == 0 {
        return Err(DiffusionError::shape(
            "x_T",
            format!("({text_batch}, N ≥ 1, {})", model.feature_dim()),
            &x.dims(),
        ));
    }
    if frames > model.max_frames() {
        return Err(DiffusionError::config(format!(
            "{frames} frames requested but the model accepts at most {}",
            model.max_frames()
        )));
    }
    Ok(())
}

fn check_batch<M: Denoiser + ?Sized>(
    guided: &GuidedDenoiser<'_, M>,
    x: &Tensor<3>,
    constraint: Option<&dyn X0Constraint>,
) -> Result<()> {
    let [batch, frames, features] = x.dims();
    let model = guided.model();
    if batch != guided.batch() || features != model.feature_dim() || frames == 0 {
        return Err(DiffusionError::shape(
            "x_T",
            format!("({}, N ≥ 1, {})", guided.batch(), model.feature_dim()),
            &x.dims(),
        ));
    }
    if frames > model.max_frames() {
        return Err(DiffusionError::config(format!(
            "{frames} frames requested but the model accepts at most {}",
            model.max_frames()
        )));
    }
    match constraint {
        Some(known) if known.dims() != x.dims() => Err(DiffusionError::shape(
            "x̂0 constraint",
            format!("{:?} like x_T", x.dims()),
            &known.dims(),
        )),
        _ => Ok(()),
    }
}
