//! The sampling settings every door takes — the CLI's `--steps/--sampler/--eta/--guidance/--seed`,
//! `semboost serve`'s request fields, a library user's struct — with their defaults and ranges
//! defined and checked here once, and the one rule that turns them into a [`SamplerConfig`]
//! (a guidance scale of exactly 1 is the conditional model alone: no unconditional pass).
//!
//! The paper samples with classifier-free guidance 2.5 (SemanticBoost `mdm/sample.py`,
//! `guidance_param`); MDM's demo makes 6 s motions; 50 DDIM steps is the respacing our
//! benchmarks and yardstick use. The upper bounds are the stated input limits
//! ([`semboost_motion::limits::MAX_STEPS`], [`semboost_motion::limits::MAX_GUIDANCE`]).

use semboost_motion::limits::MAX_STEPS;
use semboost_motion::skeleton::FPS;

use crate::guidance::{guidance_problem, guidance_scale};
use crate::respace::Respacing;
use crate::sampler::{SamplerConfig, SamplerKind};

/// Length of a motion when none is asked for, capped by the model's window (MDM's demo: 6 s).
pub const DEFAULT_SECONDS: f64 = 6.0;
/// Denoising steps when none are asked for (respaced from the model's T).
pub const DEFAULT_STEPS: usize = 50;
/// Classifier-free guidance scale when none is asked for (the paper's 2.5).
pub const DEFAULT_GUIDANCE: f32 = 2.5;

/// How to denoise: the settings a user chooses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplingSettings {
    /// Denoising steps, respaced from the model's T.
    pub steps: usize,
    /// Reverse process.
    pub kind: SamplerKind,
    /// DDIM η (0 = deterministic given the seed's x_T; ignored by DDPM).
    pub eta: f64,
    /// Classifier-free guidance scale (1 = the conditional model alone).
    pub guidance: f32,
    /// Seed of the initial noise and of every sampling step.
    pub seed: u64,
}

impl Default for SamplingSettings {
    fn default() -> Self {
        Self {
            steps: DEFAULT_STEPS,
            kind: SamplerKind::Ddim,
            eta: 0.0,
            guidance: DEFAULT_GUIDANCE,
            seed: 0,
        }
    }
}

/// A setting out of its range: `field` names it (`steps`, `guidance`, `eta`) so each door can
/// say it in its own words (`--steps`, the JSON field `steps`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{} {problem}", self.library_name())]
pub struct SamplingError {
    /// The setting: `steps`, `guidance` or `eta`.
    pub field: &'static str,
    /// What is wrong, after the name: `must be between 1 and 1000, got 0`.
    pub problem: String,
}

impl SamplingError {
    fn new(field: &'static str, problem: String) -> Self {
        Self { field, problem }
    }

    /// The message with the setting called `name` (`"--steps"`, `"steps"`).
    pub fn named(&self, name: &str) -> String {
        format!("{name} {}", self.problem)
    }

    fn library_name(&self) -> &'static str {
        match self.field {
            "guidance" => "guidance scale",
            "eta" => "DDIM η",
            other => other,
        }
    }
}

impl SamplingSettings {
    /// Every range, before any model is loaded (steps against [`MAX_STEPS`]).
    pub fn check(&self) -> Result<(), SamplingError> {
        self.check_steps(MAX_STEPS)?;
        check_guidance(self.guidance)?;
        check_eta(self.eta)
    }

    /// Every range against a model with `diffusion_steps` steps T (steps ≤ min(T, MAX_STEPS)).
    pub fn check_for_model(&self, diffusion_steps: usize) -> Result<(), SamplingError> {
        self.check_steps(diffusion_steps.min(MAX_STEPS))?;
        check_guidance(self.guidance)?;
        check_eta(self.eta)
    }

    fn check_steps(&self, cap: usize) -> Result<(), SamplingError> {
        if (1..=cap).contains(&self.steps) {
            return Ok(());
        }
        Err(SamplingError::new(
            "steps",
            format!("must be between 1 and {cap}, got {}", self.steps),
        ))
    }

    /// The sampler for a model of `diffusion_steps` steps T: `steps` respaced from T (all of
    /// them when equal), guidance off at scale 1.
    pub fn sampler_config(&self, diffusion_steps: usize) -> SamplerConfig {
        SamplerConfig {
            kind: self.kind,
            eta: self.eta,
            respacing: Respacing::for_steps(self.steps, diffusion_steps),
            guidance_scale: guidance_scale(self.guidance),
            clip_denoised: false,
            seed: self.seed,
        }
    }
}

/// A guidance scale lies within 0..=[`semboost_motion::limits::MAX_GUIDANCE`].
pub fn check_guidance(guidance: f32) -> Result<(), SamplingError> {
    match guidance_problem(guidance) {
        Some(problem) => Err(SamplingError::new("guidance", problem)),
        None => Ok(()),
    }
}

fn check_eta(eta: f64) -> Result<(), SamplingError> {
    if eta.is_finite() && (0.0..=1.0).contains(&eta) {
        return Ok(());
    }
    Err(SamplingError::new(
        "eta",
        format!("must be between 0 and 1, got {eta}"),
    ))
}

/// Frames of `seconds` at the dataset's 20 fps (rounded, at least 1); `None` for a duration
/// that is not a positive number.
pub fn seconds_to_frames(seconds: f64) -> Option<usize> {
    (seconds.is_finite() && seconds > 0.0).then(|| (seconds * FPS as f64).round().max(1.0) as usize)
}

/// The length of a motion when none is asked for: [`DEFAULT_SECONDS`], capped by `window`.
pub fn default_frames(window: usize) -> usize {
    seconds_to_frames(DEFAULT_SECONDS).unwrap_or(1).min(window)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_in_range_and_guidance_one_runs_unguided() {
        let settings = SamplingSettings::default();
        settings.check().unwrap();
        assert_eq!(settings.sampler_config(1000).guidance_scale, Some(2.5));
        let unguided = SamplingSettings {
            guidance: 1.0,
            ..settings
        };
        assert_eq!(unguided.sampler_config(1000).guidance_scale, None);
        assert_eq!(default_frames(1000), 120);
        assert_eq!(default_frames(100), 100);
    }

    #[test]
    fn each_range_names_its_setting() {
        let bad_steps = SamplingSettings {
            steps: 0,
            ..Default::default()
        };
        let e = bad_steps.check().unwrap_err();
        assert_eq!(
            e.named("--steps"),
            "--steps must be between 1 and 1000, got 0"
        );
        let too_many = SamplingSettings {
            steps: 60,
            ..Default::default()
        };
        assert_eq!(too_many.check_for_model(50).unwrap_err().field, "steps");
        let e = check_guidance(f32::NAN).unwrap_err();
        assert_eq!(
            e.to_string(),
            "guidance scale must be between 0 and 20, got NaN"
        );
        assert_eq!(check_guidance(99.0).unwrap_err().field, "guidance");
        let bad_eta = SamplingSettings {
            eta: 2.0,
            ..Default::default()
        };
        assert_eq!(bad_eta.check().unwrap_err().field, "eta");
    }
}
