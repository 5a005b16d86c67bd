//! The sampler flags `generate` and `edit` share (one definition, so the same flags sample the
//! same way in both commands). Defaults, ranges and the [`SamplerConfig`] they make are the
//! library's ([`semboost_diffusion::sampling`]).

use anyhow::anyhow;
use clap::{Args, ValueEnum};
use semboost_diffusion::sampling::{DEFAULT_GUIDANCE, DEFAULT_STEPS};
use semboost_diffusion::{LoadedModel, SamplerConfig, SamplerKind, SamplingSettings};

/// The reverse process, as a flag value.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplerArg {
    Ddim,
    Ddpm,
}

impl From<SamplerArg> for SamplerKind {
    fn from(arg: SamplerArg) -> Self {
        match arg {
            SamplerArg::Ddim => SamplerKind::Ddim,
            SamplerArg::Ddpm => SamplerKind::Ddpm,
        }
    }
}

/// Denoising settings.
#[derive(Args, Debug, Clone)]
pub struct SamplingArgs {
    /// Denoising steps (respaced from the model's T).
    #[arg(long, default_value_t = DEFAULT_STEPS)]
    pub steps: usize,
    /// Reverse process.
    #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
    pub sampler: SamplerArg,
    /// DDIM η (0 = deterministic given the seed's x_T).
    #[arg(long, default_value_t = 0.0)]
    pub eta: f64,
    /// Classifier-free guidance scale (1 = conditional model alone).
    #[arg(long, default_value_t = DEFAULT_GUIDANCE)]
    pub guidance: f32,
    /// Seed of the initial noise and of every sampling step.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl SamplingArgs {
    /// The settings the flags give.
    pub fn settings(&self) -> SamplingSettings {
        SamplingSettings {
            steps: self.steps,
            kind: self.sampler.into(),
            eta: self.eta,
            guidance: self.guidance,
            seed: self.seed,
        }
    }

    /// The flags' ranges before any model is loaded (the sampler checks them again against the
    /// model's own T); options that do nothing with the chosen sampler are warned about.
    pub fn check(&self) -> anyhow::Result<()> {
        self.settings()
            .check()
            .map_err(|e| anyhow!(e.named(&format!("--{}", e.field))))?;
        if matches!(self.sampler, SamplerArg::Ddpm) && self.eta != 0.0 {
            eprintln!("warning: --eta applies to --sampler ddim; ignored by ddpm");
        }
        Ok(())
    }

    /// The sampler for `model`.
    pub fn config(&self, model: &LoadedModel) -> SamplerConfig {
        self.settings().sampler_config(model.config.diffusion.steps)
    }
}
