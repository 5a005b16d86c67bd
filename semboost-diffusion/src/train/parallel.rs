//! Batch-parallel loss and gradients on CPU backends (issue #21): the clips of a batch are split
//! into one chunk per worker thread, each chunk runs its forward and backward as its own autodiff
//! graph, and the chunks' gradients are summed.
//!
//! Why: on burn-flex a training step of one graph keeps about one of two cores busy (only the
//! large matmuls are multi-threaded; norms, softmax, activations, copies and the backward's
//! bookkeeping run on one thread), while PyTorch spreads every op over both. Every clip's loss
//! is independent of the others' (attention, norms and DEFE's global token are per clip), so the
//! batch loss is the sum of the chunks' losses and its gradient the sum of theirs: the same
//! numbers in a different summation order. This is the inference side's
//! [`semboost_model::batch_parallel`] applied to training.
//!
//! burn's autodiff keeps one graph per set of connected nodes, behind its own lock; two chunks
//! that shared the model's parameter leaves would be merged into one graph and their backward
//! passes would wait for each other. Each chunk therefore runs on a copy of the model whose
//! parameters are fresh leaves (detached and tracked again) with the same parameter ids, so its
//! [`GradientsParams`] line up with the model's.
//!
//! The RNG draws of the step ([`noise_batch`]: steps, noise, condition dropout) are made for the
//! whole batch first, in the order of the unsplit step, so a run's samples do not depend on the
//! number of threads.

use std::ops::Range;

use burn::module::{Module, ModuleMapper, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;
use rayon::prelude::*;
use semboost_model::backend::is_cpu;
use semboost_model::Denoiser;

use crate::error::Result;
use crate::loss::{noise_batch, per_sample_loss, DiffusionBatch, NoisedBatch};
use crate::noise::SeededRng;
use crate::schedule::NoiseSchedule;
use crate::train::condition::ConditionSource;
use crate::train::config::TrainConfig;
use crate::train::grad_sum::sum_gradients;

/// The batch loss and its gradients.
pub struct LossAndGradients {
    /// Mean over the batch of the per-sample losses.
    pub loss: f32,
    /// Gradients of that mean with respect to every parameter of the model.
    pub grads: GradientsParams,
    /// Their global L2 norm, when summing the chunks computed it on the way
    /// ([`sum_gradients`]); `None`: compute it from `grads`.
    pub grad_norm: Option<f32>,
}

/// Draws the step's noise for the whole batch, then computes the loss and its gradients in one
/// chunk per worker thread of rayon's current pool (one chunk on GPU backends, with one thread,
/// or when `condition` cannot be split).
pub fn loss_and_gradients<M, C>(
    model: &M,
    schedule: &NoiseSchedule,
    config: &TrainConfig,
    batch: &DiffusionBatch,
    condition: &C,
    rng: &mut SeededRng,
) -> Result<LossAndGradients>
where
    M: Module + Denoiser + Sync,
    C: ConditionSource<M> + Sync + ?Sized,
{
    let clips = batch.motion.dims()[0];
    loss_and_gradients_of_rows(model, schedule, config, batch, condition, rng, 0..clips)
}

/// [`loss_and_gradients`] of the batch's clips `rows` only (a data-parallel rank's share,
/// [`crate::train::data_parallel`]): the noise is still drawn for the whole batch, and the loss
/// is still divided by the whole batch's size, so the ranks' results sum to the batch's.
pub fn loss_and_gradients_of_rows<M, C>(
    model: &M,
    schedule: &NoiseSchedule,
    config: &TrainConfig,
    batch: &DiffusionBatch,
    condition: &C,
    rng: &mut SeededRng,
    rows: Range<usize>,
) -> Result<LossAndGradients>
where
    M: Module + Denoiser + Sync,
    C: ConditionSource<M> + Sync + ?Sized,
{
    let noised = noise_batch(schedule, batch, config.cond_drop_prob, rng)?;
    let clips = batch.motion.dims()[0];
    if rows.start > rows.end || rows.end > clips {
        return Err(crate::error::DiffusionError::input(format!(
            "rows {rows:?} of a batch of {clips} clips"
        )));
    }
    let split = condition.splits(model) && is_cpu(&batch.motion.device());
    let threads = if split {
        rayon::current_num_threads()
    } else {
        1
    };
    let chunks: Vec<Range<usize>> = chunk_ranges(rows.len(), threads)
        .into_iter()
        .map(|c| c.start + rows.start..c.end + rows.start)
        .collect();
    let step = ChunkStep {
        batch,
        noised: &noised,
        condition,
        lambda_vel: config.lambda_vel,
        clips,
    };
    let parts: Vec<Result<(f32, GradientsParams)>> = if chunks.len() == 1 {
        vec![step.run(model, chunks[0].clone())]
    } else {
        chunks
            .par_iter()
            .map(|rows| step.run(&model.clone().map(&mut FreshLeaves), rows.clone()))
            .collect()
    };
    let mut loss = 0.0;
    let mut grads = Vec::with_capacity(parts.len());
    for part in parts {
        let (chunk_loss, chunk_grads) = part?;
        loss += chunk_loss;
        grads.push(chunk_grads);
    }
    let summed = sum_gradients(model, grads);
    Ok(LossAndGradients {
        loss,
        grads: summed.grads,
        grad_norm: summed.norm,
    })
}

/// Contiguous, near-equal clip ranges, at most one per clip and per thread.
fn chunk_ranges(clips: usize, threads: usize) -> Vec<Range<usize>> {
    let chunks = threads.clamp(1, clips.max(1));
    (0..chunks)
        .map(|c| c * clips / chunks..(c + 1) * clips / chunks)
        .collect()
}

/// What every chunk of one step shares.
struct ChunkStep<'a, C: ?Sized> {
    batch: &'a DiffusionBatch,
    noised: &'a NoisedBatch,
    condition: &'a C,
    lambda_vel: f32,
    /// Clips of the whole batch (each chunk's share of the mean is its sum over this).
    clips: usize,
}

impl<C: ?Sized> ChunkStep<'_, C> {
    /// The chunk's share of the batch loss (Σ of its per-sample losses / B) and its gradients.
    fn run<M>(&self, model: &M, rows: Range<usize>) -> Result<(f32, GradientsParams)>
    where
        M: Module + Denoiser,
        C: ConditionSource<M>,
    {
        let text = self.condition.condition_rows(model, rows.clone());
        let per_sample = per_sample_loss(
            model,
            &self.batch.rows(rows.clone()),
            &self.noised.rows(rows),
            &text,
            self.lambda_vel,
        )?;
        let share: Tensor<1> = per_sample.sum().div_scalar(self.clips as f32);
        let value = share.clone().into_scalar::<f32>();
        Ok((value, GradientsParams::from_grads(share.backward(), model)))
    }
}

/// Gives every float parameter a fresh autodiff leaf (same value, same id), so a chunk's graph
/// shares no node with another chunk's.
struct FreshLeaves;

impl ModuleMapper for FreshLeaves {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        if !param.is_require_grad() {
            return param;
        }
        param.map(|tensor| tensor.detach().require_grad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_the_batch_once_in_order() {
        assert_eq!(chunk_ranges(32, 2), vec![0..16, 16..32]);
        assert_eq!(chunk_ranges(5, 2), vec![0..2, 2..5]);
        assert_eq!(chunk_ranges(2, 8), vec![0..1, 1..2]);
        assert_eq!(chunk_ranges(7, 1), vec![0..7]);
        assert_eq!(chunk_ranges(0, 2), vec![0..0]);
    }
}
