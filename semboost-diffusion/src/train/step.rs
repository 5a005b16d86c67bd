//! One optimiser step: loss, backward (batch-parallel on CPU, [`crate::train::parallel`]),
//! global-norm clipping, AdamW.

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use semboost_model::Denoiser;

use crate::error::{DiffusionError, Result};
use crate::loss::DiffusionBatch;
use crate::noise::SeededRng;
use crate::schedule::NoiseSchedule;
use crate::train::clip::{clip_to_max_norm, global_grad_norm};
use crate::train::condition::ConditionSource;
use crate::train::config::TrainConfig;
use crate::train::data_parallel::{shard_rows, sum_over_ranks, AllReduce};
use crate::train::parallel::{loss_and_gradients_of_rows, LossAndGradients};

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// The step's 0-based index.
    pub step: u64,
    /// Batch loss before the update.
    pub loss: f32,
    /// Global gradient norm before clipping.
    pub grad_norm: f32,
    /// Learning rate used.
    pub lr: f64,
}

/// Runs step `step` on `model` (on an autodiff device) and returns the updated model. The input
/// model is left untouched, so on error (e.g. [`DiffusionError::NonFiniteLoss`]) the caller still
/// holds the last good weights and no optimiser state has changed.
#[allow(clippy::too_many_arguments)]
pub fn train_step<M, C>(
    model: &M,
    optimizer: &mut ModuleOptimizer,
    schedule: &NoiseSchedule,
    config: &TrainConfig,
    batch: &DiffusionBatch,
    condition: &C,
    rng: &mut SeededRng,
    step: u64,
) -> Result<(M, StepStats)>
where
    M: Module + Denoiser + Sync,
    C: ConditionSource<M> + Sync + ?Sized,
{
    train_step_in_group(
        model, optimizer, schedule, config, batch, condition, rng, step, None,
    )
}

/// [`train_step`] as one rank of a data-parallel `group` (none: the whole batch here): this
/// rank's rows of the batch ([`shard_rows`]), then the loss and gradients summed over the ranks
/// before clipping and AdamW, so every rank makes the same update
/// ([`crate::train::data_parallel`]).
#[allow(clippy::too_many_arguments)]
pub fn train_step_in_group<M, C>(
    model: &M,
    optimizer: &mut ModuleOptimizer,
    schedule: &NoiseSchedule,
    config: &TrainConfig,
    batch: &DiffusionBatch,
    condition: &C,
    rng: &mut SeededRng,
    step: u64,
    group: Option<&dyn AllReduce>,
) -> Result<(M, StepStats)>
where
    M: Module + Denoiser + Sync,
    C: ConditionSource<M> + Sync + ?Sized,
{
    let clips = batch.motion.dims()[0];
    let rows = match group {
        Some(g) => shard_rows(clips, g.rank(), g.ranks()),
        None => 0..clips,
    };
    let LossAndGradients {
        loss,
        grads,
        grad_norm,
    } = loss_and_gradients_of_rows(model, schedule, config, batch, condition, rng, rows)?;
    let (loss_value, mut grads, known_norm) = match group {
        Some(g) => {
            let (loss, grads) = sum_over_ranks(model, loss, grads, g, step)?;
            (loss, grads, None)
        }
        None => (loss, grads, grad_norm),
    };
    if !loss_value.is_finite() {
        return Err(DiffusionError::NonFiniteLoss {
            step,
            loss: loss_value,
        });
    }
    let grad_norm = known_norm.unwrap_or_else(|| global_grad_norm(model, &grads));
    if let Some(max_norm) = config.optimizer.grad_clip_norm {
        clip_to_max_norm(model, &mut grads, grad_norm, max_norm);
    }
    if !grad_norm.is_finite() {
        return Err(DiffusionError::NonFiniteGradient { step });
    }
    let lr = config.lr.lr_at(step);
    let updated = optimizer.step(lr, model.clone(), grads);
    Ok((
        updated,
        StepStats {
            step,
            loss: loss_value,
            grad_norm,
            lr,
        },
    ))
}
