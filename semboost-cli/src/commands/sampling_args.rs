//! The sampler flags `generate` and `edit` share (one definition, so the same flags sample the
//! same way in both commands), and the [`SamplerConfig`] they describe for a checkpoint.

use anyhow::bail;
use clap::Args;
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::{Respacing, SamplerConfig, SamplerKind};
use semboost_enhance::limits::{MAX_GUIDANCE, MAX_STEPS};

use super::generate::SamplerArg;

/// Denoising settings.
#[derive(Args, Debug, Clone)]
pub struct SamplingArgs {
    /// Denoising steps (respaced from the model's T).
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Reverse process.
    #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
    pub sampler: SamplerArg,
    /// DDIM η (0 = deterministic given the seed's x_T).
    #[arg(long, default_value_t = 0.0)]
    pub eta: f64,
    /// Classifier-free guidance scale (1 = conditional model alone).
    #[arg(long, default_value_t = 2.5)]
    pub guidance: f32,
    /// Seed of the initial noise and of every sampling step.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl SamplingArgs {
    /// The flags' ranges before any model is loaded (the sampler checks them again against the
    /// model's own T); options that do nothing with the chosen sampler are warned about.
    pub fn check(&self) -> anyhow::Result<()> {
        if !(1..=MAX_STEPS).contains(&self.steps) {
            bail!(
                "--steps must be between 1 and {MAX_STEPS}, got {}",
                self.steps
            );
        }
        if !(self.guidance.is_finite() && (0.0..=MAX_GUIDANCE).contains(&self.guidance)) {
            bail!(
                "--guidance must be between 0 and {MAX_GUIDANCE}, got {}",
                self.guidance
            );
        }
        if !(self.eta.is_finite() && (0.0..=1.0).contains(&self.eta)) {
            bail!("--eta must be between 0 and 1, got {}", self.eta);
        }
        if matches!(self.sampler, SamplerArg::Ddpm) && self.eta != 0.0 {
            eprintln!("warning: --eta applies to --sampler ddim; ignored by ddpm");
        }
        Ok(())
    }

    /// The sampler for `model`: `--steps` respaced from the model's T (all of them when
    /// equal), guidance off at scale 1.
    pub fn config(&self, model: &LoadedModel) -> SamplerConfig {
        SamplerConfig {
            kind: match self.sampler {
                SamplerArg::Ddim => SamplerKind::Ddim,
                SamplerArg::Ddpm => SamplerKind::Ddpm,
            },
            eta: self.eta,
            respacing: Respacing::for_steps(self.steps, model.config.diffusion.steps),
            guidance_scale: (self.guidance != 1.0).then_some(self.guidance),
            clip_denoised: false,
            seed: self.seed,
        }
    }
}
