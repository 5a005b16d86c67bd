//! Training settings, serialisable so the CLI's TOML can carry them (unknown keys are rejected).

use burn::optim::ModuleOptimizer;
use serde::{Deserialize, Serialize};

use crate::ema::EmaConfig;
use crate::error::{DiffusionError, Result};
use crate::train::adamw::{AdamWParams, FusedAdamW};
use crate::train::lr::LrScheduleConfig;

/// Default classifier-free condition dropout (MDM's `cond_mask_prob`).
pub const DEFAULT_COND_DROP_PROB: f64 = 0.1;
/// AdamW ε (PyTorch's default, which the reference trainers use).
pub const DEFAULT_ADAM_EPSILON: f32 = 1e-8;

/// AdamW and gradient clipping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerConfig {
    /// First-moment decay.
    #[serde(default = "default_beta1")]
    pub beta1: f32,
    /// Second-moment decay.
    #[serde(default = "default_beta2")]
    pub beta2: f32,
    /// Denominator offset.
    #[serde(default = "default_epsilon")]
    pub epsilon: f32,
    /// Decoupled weight decay.
    #[serde(default)]
    pub weight_decay: f32,
    /// Clip the global gradient norm to this value (`None` = no clipping).
    #[serde(default)]
    pub grad_clip_norm: Option<f32>,
}

fn default_beta1() -> f32 {
    0.9
}
fn default_beta2() -> f32 {
    0.999
}
fn default_epsilon() -> f32 {
    DEFAULT_ADAM_EPSILON
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            beta1: default_beta1(),
            beta2: default_beta2(),
            epsilon: DEFAULT_ADAM_EPSILON,
            weight_decay: 0.0,
            grad_clip_norm: None,
        }
    }
}

impl OptimizerConfig {
    /// A fresh AdamW (clipping is applied by the train step, globally): burn's, with its
    /// update done in one pass on burn-flex ([`FusedAdamW`]).
    pub fn init(&self) -> ModuleOptimizer {
        ModuleOptimizer::from(FusedAdamW::new(self.adamw_params()))
    }

    /// The AdamW hyper-parameters of this config.
    pub fn adamw_params(&self) -> AdamWParams {
        AdamWParams {
            beta_1: self.beta1,
            beta_2: self.beta2,
            epsilon: self.epsilon,
            weight_decay: self.weight_decay,
        }
    }

    fn validate(&self) -> Result<()> {
        let unit = |v: f32| (0.0..1.0).contains(&v);
        if !unit(self.beta1) || !unit(self.beta2) {
            return Err(DiffusionError::config("AdamW betas must lie in [0, 1)"));
        }
        if !(self.epsilon > 0.0 && self.weight_decay >= 0.0) {
            return Err(DiffusionError::config(
                "AdamW ε must be > 0 and weight decay ≥ 0",
            ));
        }
        if let Some(c) = self.grad_clip_norm {
            if !(c.is_finite() && c > 0.0) {
                return Err(DiffusionError::config(format!(
                    "grad_clip_norm must be > 0, got {c}"
                )));
            }
        }
        Ok(())
    }
}

/// Everything the training loop needs besides the model and the data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Learning-rate schedule.
    pub lr: LrScheduleConfig,
    /// AdamW and clipping.
    #[serde(default)]
    pub optimizer: OptimizerConfig,
    /// Probability of dropping a sample's text condition (classifier-free guidance).
    #[serde(default = "default_cond_drop")]
    pub cond_drop_prob: f64,
    /// Weight averaging (`None` = off).
    #[serde(default)]
    pub ema: Option<EmaConfig>,
    /// Clips per optimiser step.
    pub batch_size: usize,
    /// Total optimiser steps of the run.
    pub max_steps: u64,
    /// Seed of the data order and of every random draw in training.
    #[serde(default)]
    pub seed: u64,
    /// Weight of the velocity term (MDM's `lambda_vel`), here on the normalised features'
    /// frame-to-frame differences ([`crate::loss::velocity_l2`]); 0 = the plain x0 objective.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lambda_vel: f32,
    /// Devices of this machine to train on data-parallel, one rank each, e.g.
    /// `["cuda:0", "cuda:1"]` (`semboost train` starts a process per device; see
    /// [`crate::train::data_parallel`]). Empty: one process on the `--device` flag's device.
    /// `batch_size` stays the global batch, so the run's numbers do not depend on this list and
    /// a run may resume on another one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<String>,
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn default_cond_drop() -> f64 {
    DEFAULT_COND_DROP_PROB
}

impl TrainConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<()> {
        self.lr.validate()?;
        self.optimizer.validate()?;
        if !(0.0..=1.0).contains(&self.cond_drop_prob) {
            return Err(DiffusionError::config(format!(
                "cond_drop_prob must lie in [0, 1], got {}",
                self.cond_drop_prob
            )));
        }
        if let Some(ema) = &self.ema {
            if !(0.0..1.0).contains(&ema.decay) {
                return Err(DiffusionError::config(format!(
                    "EMA decay must lie in [0, 1), got {}",
                    ema.decay
                )));
            }
        }
        if self.batch_size == 0 {
            return Err(DiffusionError::config("batch_size must be ≥ 1"));
        }
        if !(self.lambda_vel.is_finite() && self.lambda_vel >= 0.0) {
            return Err(DiffusionError::config(format!(
                "lambda_vel must be a finite weight ≥ 0, got {}",
                self.lambda_vel
            )));
        }
        Ok(())
    }
}
