//! A resumable training loop over any `Denoiser + Module` (docs/design.md §Checkpoints).
//!
//! All randomness (data order, crops, timesteps, noise, condition dropout) comes from the
//! trainer's seeded stream and epoch permutations, and a checkpoint stores the weights, the AdamW
//! moments, the EMA, the step, the stream position and the data cursor. A run resumed from step k
//! therefore computes exactly the losses an uninterrupted run computes after step k.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use semboost_model::Denoiser;
use serde::{Deserialize, Serialize};

use crate::ema::Ema;
use crate::error::{DiffusionError, Result};
use crate::loss::DiffusionBatch;
use crate::noise::{RngState, SeededRng};
use crate::schedule::NoiseSchedule;
use crate::train::condition::ConditionSource;
use crate::train::config::TrainConfig;
use crate::train::data_order::DataOrder;
use crate::train::data_parallel::{check_group, AllReduce};
use crate::train::step::{train_step_in_group, StepStats};

/// Weights of the trained model (burnpack).
pub const MODEL_FILE: &str = "model.bpk";
/// Weights of the moving average (burnpack), when EMA is on.
pub const EMA_FILE: &str = "ema.bpk";
/// AdamW state (burnpack).
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
/// Step, RNG and data-order state (JSON).
pub const STATE_FILE: &str = "trainer.json";
/// Version of [`TrainerState`]'s layout; bumped on incompatible changes.
pub const STATE_FORMAT: u32 = 1;

/// Supplies training batches. Randomness it needs (random crops, augmentation) must come from
/// `rng`, so that it is part of the checkpointed stream.
pub trait BatchSource<M> {
    /// The text condition type of a batch (precomputed or encoded inside the step).
    type Condition: ConditionSource<M> + Sync;

    /// Number of training clips.
    fn len(&self) -> usize;

    /// Whether there are no clips.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The batch of clips `indices`, as tensors on `device`.
    fn batch(
        &mut self,
        indices: &[usize],
        rng: &mut SeededRng,
        device: &Device,
    ) -> Result<(DiffusionBatch, Self::Condition)>;
}

/// The non-tensor part of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    /// Layout version, [`STATE_FORMAT`].
    pub format: u32,
    /// Optimiser steps done.
    pub step: u64,
    /// Position of the random stream.
    pub rng: RngState,
    /// Position in the data.
    pub data_order: DataOrder,
    /// EMA updates done (`None` when EMA is off).
    pub ema_updates: Option<u64>,
    /// Loss of the last step.
    pub last_loss: Option<f32>,
}

/// Model, optimiser, EMA and the run's position.
pub struct Trainer<M: Module + Denoiser + Sync> {
    model: M,
    optimizer: ModuleOptimizer,
    ema: Option<Ema<M>>,
    schedule: NoiseSchedule,
    config: TrainConfig,
    rng: SeededRng,
    data_order: DataOrder,
    step: u64,
    last_loss: Option<f32>,
    device: Device,
    /// The data-parallel group this trainer is one rank of, if any.
    group: Option<Arc<dyn AllReduce>>,
}

impl<M: Module + Denoiser + Sync> Trainer<M> {
    /// A fresh run of `model` (whose parameters live on the autodiff `device`) over `data_len`
    /// clips.
    pub fn new(
        model: M,
        schedule: NoiseSchedule,
        config: TrainConfig,
        data_len: usize,
        device: Device,
    ) -> Result<Self> {
        config.validate()?;
        let ema = config.ema.clone().map(|c| Ema::new(&model, c));
        Ok(Self {
            optimizer: config.optimizer.init(),
            rng: SeededRng::new(config.seed),
            data_order: DataOrder::new(data_len, config.seed),
            model,
            ema,
            schedule,
            config,
            step: 0,
            last_loss: None,
            device,
            group: None,
        })
    }

    /// Continues the run saved in `dir` by [`Trainer::save`]. `model` gives the structure (its
    /// weights are replaced); `config` must be the run's config.
    pub fn resume(
        model: M,
        schedule: NoiseSchedule,
        config: TrainConfig,
        device: Device,
        dir: &Path,
    ) -> Result<Self> {
        config.validate()?;
        let state: TrainerState = read_state(&dir.join(STATE_FILE))?;
        let model = model
            .try_load_record(read_module_record(&dir.join(MODEL_FILE))?)
            .map_err(|e| DiffusionError::checkpoint(dir.join(MODEL_FILE), e))?;
        let optimizer = config.optimizer.init().load_record(
            burn::optim::OptimizerRecord::from_bytes(read_bytes(&dir.join(OPTIMIZER_FILE))?)
                .map_err(|e| DiffusionError::checkpoint(dir.join(OPTIMIZER_FILE), e))?,
        );
        let ema = match (&config.ema, state.ema_updates) {
            (None, _) => None,
            (Some(c), Some(updates)) => {
                let path = dir.join(EMA_FILE);
                let record = read_module_record(&path)?;
                Some(
                    Ema::from_record(&model, record, c.clone(), updates)
                        .map_err(|e| DiffusionError::checkpoint(path, e))?,
                )
            }
            (Some(_), None) => {
                return Err(DiffusionError::checkpoint(
                    dir,
                    "the config enables EMA but the checkpoint has none",
                ))
            }
        };
        let rng = SeededRng::from_state(&state.rng)
            .ok_or_else(|| DiffusionError::checkpoint(dir.join(STATE_FILE), "bad RNG state"))?;
        Ok(Self {
            model,
            optimizer,
            ema,
            schedule,
            config,
            rng,
            data_order: state.data_order,
            step: state.step,
            last_loss: state.last_loss,
            device,
            group: None,
        })
    }

    /// Makes this trainer one rank of a data-parallel `group`: from now on each step computes
    /// this rank's rows of the global batch and sums the gradients over the ranks. Checks first
    /// that the batch has a clip for every rank and that all ranks start at the same step with
    /// the same weights ([`check_group`]).
    pub fn join_group(&mut self, group: Arc<dyn AllReduce>) -> Result<()> {
        if self.config.batch_size < group.ranks() {
            return Err(DiffusionError::config(format!(
                "[train] batch_size {} is smaller than the {} data-parallel ranks; each rank needs at least one clip",
                self.config.batch_size,
                group.ranks()
            )));
        }
        check_group(&self.model, group.as_ref(), self.step)?;
        self.group = Some(group);
        Ok(())
    }

    /// The data-parallel group, if this trainer is a rank of one.
    pub fn group(&self) -> Option<&dyn AllReduce> {
        self.group.as_deref()
    }

    /// One optimiser step on the next batch of `source`. On error the trainer is unchanged
    /// (same weights, optimiser, stream and data position).
    pub fn step<S: BatchSource<M>>(&mut self, source: &mut S) -> Result<StepStats> {
        if source.len() != self.data_order.len {
            return Err(DiffusionError::config(format!(
                "the data source has {} clips but the run was started with {}",
                source.len(),
                self.data_order.len
            )));
        }
        let mut rng = self.rng.clone();
        let mut order = self.data_order.clone();
        let indices = order.next_batch(self.config.batch_size)?;
        let (batch, condition) = source.batch(&indices, &mut rng, &self.device)?;
        let mut optimizer = self.optimizer.clone();
        let (model, stats) = train_step_in_group(
            &self.model,
            &mut optimizer,
            &self.schedule,
            &self.config,
            &batch,
            &condition,
            &mut rng,
            self.step,
            self.group.as_deref(),
        )?;
        if let Some(ema) = &mut self.ema {
            ema.update(&model);
        }
        self.model = model;
        self.optimizer = optimizer;
        self.rng = rng;
        self.data_order = order;
        self.step += 1;
        self.last_loss = Some(stats.loss);
        Ok(stats)
    }

    /// Steps until `config.max_steps`. `observer` sees every step (log, progress bar, periodic
    /// [`Trainer::save`]) and may stop the run early with `ControlFlow::Break`.
    pub fn run<S: BatchSource<M>>(
        &mut self,
        source: &mut S,
        observer: &mut dyn FnMut(&Self, &StepStats) -> ControlFlow<()>,
    ) -> Result<()> {
        while self.step < self.config.max_steps {
            let stats = self.step(source)?;
            if observer(self, &stats).is_break() {
                break;
            }
        }
        Ok(())
    }

    /// Writes the checkpoint files into `dir` (created if needed), each atomically. Use
    /// [`write_dir_atomically`] to make the whole directory appear at once.
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| DiffusionError::checkpoint(dir, e))?;
        write_record(&dir.join(MODEL_FILE), self.model.clone().into_record())?;
        if let Some(ema) = &self.ema {
            write_record(&dir.join(EMA_FILE), ema.record())?;
        }
        let path = dir.join(OPTIMIZER_FILE);
        let bytes = self
            .optimizer
            .into_bytes()
            .map_err(|e| DiffusionError::checkpoint(&path, e))?;
        write_bytes(&path, &bytes)?;
        let path = dir.join(STATE_FILE);
        let json = serde_json::to_vec_pretty(&self.state())
            .map_err(|e| DiffusionError::checkpoint(&path, e))?;
        write_bytes(&path, &json)
    }

    /// The run's position.
    pub fn state(&self) -> TrainerState {
        TrainerState {
            format: STATE_FORMAT,
            step: self.step,
            rng: self.rng.state(),
            data_order: self.data_order.clone(),
            ema_updates: self.ema.as_ref().map(Ema::updates),
            last_loss: self.last_loss,
        }
    }

    /// Optimiser steps done.
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// The model being trained (autodiff device).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The moving average, when enabled.
    pub fn ema(&self) -> Option<&Ema<M>> {
        self.ema.as_ref()
    }

    /// The weights to sample with: the EMA when enabled, else a plain snapshot of the model.
    pub fn sampling_model(&self) -> M {
        match &self.ema {
            Some(ema) => ema.model().clone(),
            None => self.model.valid(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The training schedule.
    pub fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }
}

/// Writes the directory `final_dir` whole: `fill` writes into a hidden sibling, renamed over
/// `final_dir` only when it succeeds. An existing `final_dir` is replaced only when it holds
/// just what semboost wrote there (`semboost_motion::io::write_dir`).
pub fn write_dir_atomically(
    final_dir: &Path,
    fill: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    semboost_motion::io::write_dir(final_dir, fill)
}

pub(crate) fn write_record(path: &Path, record: ModuleRecord) -> Result<()> {
    let bytes = record
        .into_bytes()
        .map_err(|e| DiffusionError::checkpoint(path, e))?;
    write_bytes(path, &bytes)
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    semboost_motion::io::atomic_write_bytes(path, bytes)
        .map_err(|e| DiffusionError::checkpoint(path, e))
}

fn read_bytes(path: &Path) -> Result<Bytes> {
    let data = std::fs::read(path).map_err(|e| DiffusionError::checkpoint(path, e))?;
    Ok(Bytes::from_bytes_vec(data))
}

fn read_module_record(path: &Path) -> Result<ModuleRecord> {
    ModuleRecord::from_bytes(read_bytes(path)?).map_err(|e| DiffusionError::checkpoint(path, e))
}

fn read_state(path: &Path) -> Result<TrainerState> {
    let text = std::fs::read(path).map_err(|e| DiffusionError::checkpoint(path, e))?;
    let state: TrainerState =
        serde_json::from_slice(&text).map_err(|e| DiffusionError::checkpoint(path, e))?;
    if state.format != STATE_FORMAT {
        return Err(DiffusionError::checkpoint(
            path,
            format!(
                "state format {} (this build reads {STATE_FORMAT})",
                state.format
            ),
        ));
    }
    Ok(state)
}
