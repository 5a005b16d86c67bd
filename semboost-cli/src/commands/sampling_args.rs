//! The sampler flags `edit` shares with `generate` (same names and defaults), and the
//! [`SamplerConfig`] they describe for a checkpoint — built exactly as `generate` builds it, so
//! the same flags sample the same way in both commands.

use clap::Args;
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::{Respacing, SamplerConfig, SamplerKind};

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

/// `generate`'s sampler for `model` from these settings.
pub fn sampler_config(
    model: &LoadedModel,
    steps: usize,
    sampler: SamplerArg,
    eta: f64,
    guidance: f32,
    seed: u64,
) -> SamplerConfig {
    SamplerConfig {
        kind: match sampler {
            SamplerArg::Ddim => SamplerKind::Ddim,
            SamplerArg::Ddpm => SamplerKind::Ddpm,
        },
        eta,
        respacing: if steps == model.config.diffusion.steps {
            Respacing::Full
        } else {
            Respacing::Steps(steps)
        },
        guidance_scale: (guidance != 1.0).then_some(guidance),
        clip_denoised: false,
        seed,
    }
}

impl SamplingArgs {
    /// The sampler for `model`.
    pub fn config(&self, model: &LoadedModel) -> SamplerConfig {
        sampler_config(
            model,
            self.steps,
            self.sampler,
            self.eta,
            self.guidance,
            self.seed,
        )
    }
}
