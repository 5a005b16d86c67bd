//! Learning-rate schedule: linear warm-up, then a cosine decay restarted every `cycle_steps`
//! optimiser steps (SGDR-style warm restarts, Loshchilov & Hutter 2017). A pure function of the
//! step, so a resumed run needs no scheduler state.

use serde::{Deserialize, Serialize};

use crate::error::{DiffusionError, Result};

/// The schedule's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LrScheduleConfig {
    /// Peak learning rate (after warm-up, at the start of each cycle).
    pub lr: f64,
    /// Floor of the cosine.
    #[serde(default)]
    pub min_lr: f64,
    /// Steps of linear warm-up from lr/warmup_steps to lr (0 = none).
    #[serde(default)]
    pub warmup_steps: u64,
    /// Length of one cosine cycle after warm-up; the cosine restarts at `lr` after each.
    pub cycle_steps: u64,
}

impl LrScheduleConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(DiffusionError::config(format!(
                "lr must be > 0, got {}",
                self.lr
            )));
        }
        if !(self.min_lr.is_finite() && (0.0..=self.lr).contains(&self.min_lr)) {
            return Err(DiffusionError::config(format!(
                "min_lr must lie in [0, lr], got {}",
                self.min_lr
            )));
        }
        if self.cycle_steps == 0 {
            return Err(DiffusionError::config("cycle_steps must be ≥ 1"));
        }
        Ok(())
    }

    /// Learning rate used by the optimiser step with 0-based index `step`.
    pub fn lr_at(&self, step: u64) -> f64 {
        if step < self.warmup_steps {
            return self.lr * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let position = (step - self.warmup_steps) % self.cycle_steps;
        let progress = position as f64 / self.cycle_steps as f64;
        self.min_lr
            + 0.5 * (self.lr - self.min_lr) * (1.0 + (std::f64::consts::PI * progress).cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXACT: f64 = 1e-15;

    #[test]
    fn warms_up_then_cycles() {
        let s = LrScheduleConfig {
            lr: 1e-3,
            min_lr: 1e-5,
            warmup_steps: 10,
            cycle_steps: 100,
        };
        s.validate().unwrap();
        assert!((s.lr_at(0) - 1e-4).abs() < EXACT);
        assert!((s.lr_at(9) - 1e-3).abs() < EXACT);
        assert!((s.lr_at(10) - 1e-3).abs() < EXACT);
        assert!((s.lr_at(60) - (1e-5 + 0.5 * (1e-3 - 1e-5))).abs() < EXACT);
        assert!(s.lr_at(109) < 1.1e-5);
        assert!((s.lr_at(110) - 1e-3).abs() < EXACT, "restarts");
        assert!((s.lr_at(160) - s.lr_at(60)).abs() < EXACT);
    }

    #[test]
    fn rejects_bad_settings() {
        let ok = LrScheduleConfig {
            lr: 1e-3,
            min_lr: 0.0,
            warmup_steps: 0,
            cycle_steps: 10,
        };
        semboost_motion::assert_err!(LrScheduleConfig {
                lr: 0.0,
                ..ok.clone()
            }
            .validate(), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("lr must be > 0, got 0"));
        semboost_motion::assert_err!(LrScheduleConfig {
                min_lr: 1.0,
                ..ok.clone()
            }
            .validate(), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("min_lr must lie in [0, lr], got 1"));
        semboost_motion::assert_err!(LrScheduleConfig {
                cycle_steps: 0,
                ..ok
            }
            .validate(), Err(crate::DiffusionError::InvalidConfig(m)) if m.contains("cycle_steps must be ≥ 1"));
    }
}
