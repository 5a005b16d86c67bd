//! Exponential moving average of module weights (MDM's `--use_ema`, improved-diffusion's
//! `update_ema`): θ̄ ← d·θ̄ + (1 − d)·θ after every optimiser step. Sampling from θ̄ gives
//! smoother motions than the raw weights.
//!
//! The shadow copy is a plain (non-autodiff) snapshot of the model. Parameters are matched by
//! module path with a [`ModuleVisitor`] / [`ModuleMapper`] pair, so any `#[derive(Module)]` works.

use std::collections::HashMap;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::store::ModuleRecord;
use burn::tensor::Tensor;
use serde::{Deserialize, Serialize};

/// Default decay (MDM's `avg_model_beta`).
pub const DEFAULT_EMA_DECAY: f64 = 0.9999;

/// EMA settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmaConfig {
    /// Decay d per update.
    #[serde(default = "default_decay")]
    pub decay: f64,
    /// Ramp the decay as min(d, (1 + n)/(10 + n)) over the first updates, so the average is not
    /// dominated by the random initialisation in short runs.
    #[serde(default)]
    pub warmup: bool,
}

fn default_decay() -> f64 {
    DEFAULT_EMA_DECAY
}

impl Default for EmaConfig {
    fn default() -> Self {
        Self {
            decay: DEFAULT_EMA_DECAY,
            warmup: false,
        }
    }
}

/// The moving average of a module's float parameters.
#[derive(Clone, Debug)]
pub struct Ema<M: Module> {
    shadow: M,
    config: EmaConfig,
    updates: u64,
}

impl<M: Module> Ema<M> {
    /// Starts the average at the current weights of `model`.
    pub fn new(model: &M, config: EmaConfig) -> Self {
        Self {
            shadow: model.valid(),
            config,
            updates: 0,
        }
    }

    /// Rebuilds an average saved with [`Ema::record`] onto the structure of `template`.
    pub fn from_record(
        template: &M,
        record: ModuleRecord,
        config: EmaConfig,
        updates: u64,
    ) -> Result<Self, burn::store::RecordError> {
        Ok(Self {
            shadow: template.valid().try_load_record(record)?,
            config,
            updates,
        })
    }

    /// The decay applied at the next update.
    pub fn current_decay(&self) -> f64 {
        let n = self.updates as f64;
        if self.config.warmup {
            self.config.decay.min((1.0 + n) / (10.0 + n))
        } else {
            self.config.decay
        }
    }

    /// θ̄ ← d·θ̄ + (1 − d)·θ with θ the parameters of `model` (same module structure).
    pub fn update(&mut self, model: &M) {
        let decay = self.current_decay();
        let mut collector = Collector::default();
        model.visit(&mut collector);
        let mut mapper = Blend {
            path: Vec::new(),
            live: collector.tensors,
            decay,
        };
        self.shadow = self.shadow.clone().map(&mut mapper);
        self.updates += 1;
    }

    /// The averaged model (plain device, ready for sampling).
    pub fn model(&self) -> &M {
        &self.shadow
    }

    /// Number of updates so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The settings.
    pub fn config(&self) -> &EmaConfig {
        &self.config
    }

    /// The averaged weights as a record (for checkpoints).
    pub fn record(&self) -> ModuleRecord {
        self.shadow.clone().into_record()
    }
}

/// Collects every float parameter, flattened, keyed by its module path.
#[derive(Default)]
struct Collector {
    path: Vec<String>,
    tensors: HashMap<String, Tensor<1>>,
}

impl ModuleVisitor for Collector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let flat = param.val().inner().flatten::<1>(0, D - 1);
        self.tensors.insert(self.path.join("."), flat);
    }
}

/// Blends each shadow parameter with the live one at the same path.
struct Blend {
    path: Vec<String>,
    live: HashMap<String, Tensor<1>>,
    decay: f64,
}

impl ModuleMapper for Blend {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        // Same module type ⇒ every path exists with the same shape; a missing one stays as is.
        let Some(live) = self.live.remove(&self.path.join(".")) else {
            return param;
        };
        let decay = self.decay as f32;
        param.map(|shadow| {
            let live = live.reshape(shadow.dims()).to_device(&shadow.device());
            shadow.mul_scalar(decay) + live.mul_scalar(1.0 - decay)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};

    /// f32 round-off of one blend.
    const F32_TOLERANCE: f32 = 1e-6;

    fn weights(l: &Linear) -> Vec<f32> {
        l.weight.val().into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn update_blends_towards_the_live_weights() {
        let device = semboost_model::test_device();
        let start = LinearConfig::new(3, 2).init(&device);
        let target = LinearConfig::new(3, 2).init(&device);
        let mut ema = Ema::new(
            &start,
            EmaConfig {
                decay: 0.75,
                warmup: false,
            },
        );
        ema.update(&target);
        let (s, t, e) = (weights(&start), weights(&target), weights(ema.model()));
        for i in 0..s.len() {
            let want = 0.75 * s[i] + 0.25 * t[i];
            assert!((e[i] - want).abs() < F32_TOLERANCE, "{} vs {want}", e[i]);
        }
        assert_eq!(ema.updates(), 1);
    }

    #[test]
    fn warmup_ramps_the_decay() {
        let device = semboost_model::test_device();
        let model = LinearConfig::new(2, 2).init(&device);
        let mut ema = Ema::new(
            &model,
            EmaConfig {
                decay: 0.999,
                warmup: true,
            },
        );
        assert!((ema.current_decay() - 0.1).abs() < 1e-12);
        ema.update(&model);
        assert!((ema.current_decay() - 2.0 / 11.0).abs() < 1e-12);
    }
}
