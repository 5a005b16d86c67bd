//! The training objective: x0 prediction with MDM's masked L2 (`masked_l2` in MDM's
//! `gaussian_diffusion.py`, SemanticBoost §3.2), with classifier-free condition dropout.

use std::ops::Range;

use burn::tensor::{Bool, Int, Tensor};
use semboost_model::{Denoiser, TextCondition};

use crate::error::{DiffusionError, Result};
use crate::gaussian::q_sample;
use crate::noise::SeededRng;
use crate::schedule::NoiseSchedule;

/// Per-sample masked mean squared error: Σ over valid frames and features of (a − b)², divided by
/// (valid frames × F). A sample with no valid frame contributes 0 instead of NaN.
///
/// # Shapes
/// - `a`, `b`: `(B, N, F)`; `frame_mask`: `(B, N)`, `true` at valid frames
/// - output: `(B)`
pub fn masked_l2(a: Tensor<3>, b: Tensor<3>, frame_mask: Tensor<2, Bool>) -> Tensor<1> {
    let [batch, frames, features] = a.dims();
    let mask = frame_mask.float().reshape([batch, frames, 1]);
    let squared = (a - b).square() * mask.clone();
    let total = squared
        .reshape([batch, frames * features])
        .sum_dim(1)
        .reshape([batch]);
    let entries = mask
        .reshape([batch, frames])
        .sum_dim(1)
        .reshape([batch])
        .mul_scalar(features as f32);
    total / entries.clamp_min(1.0)
}

/// Per-sample masked L2 of the frame-to-frame differences, over the frame pairs whose both frames
/// are valid: MDM's velocity loss (`lambda_vel`, there on joint positions) on the features. The
/// plain x0 objective weights an error by its size only; a briefly trained model then learns a
/// clip's slow part first (where the pelvis is, whether an arm is up) and leaves out its fast
/// part (a jump's flight, a wave's swing, the feet's steps). This term weights fast changes up.
///
/// # Shapes
/// - `a`, `b`: `(B, N, F)` with N ≥ 2; `frame_mask`: `(B, N)`
/// - output: `(B)`
pub fn velocity_l2(a: Tensor<3>, b: Tensor<3>, frame_mask: Tensor<2, Bool>) -> Tensor<1> {
    let [batch, frames, features] = a.dims();
    let step = |x: Tensor<3>| {
        x.clone().slice([0..batch, 1..frames, 0..features])
            - x.slice([0..batch, 0..frames - 1, 0..features])
    };
    let pairs = frame_mask
        .clone()
        .slice([0..batch, 1..frames])
        .bool_and(frame_mask.slice([0..batch, 0..frames - 1]));
    masked_l2(step(a), step(b), pairs)
}

/// One mini-batch of the training data, already normalised.
#[derive(Clone, Debug)]
pub struct DiffusionBatch {
    /// Clean motions x0, `(B, N, F)`, zero-padded after each clip's length.
    pub motion: Tensor<3>,
    /// `(B, N)`, `true` at valid frames.
    pub frame_mask: Tensor<2, Bool>,
}

impl DiffusionBatch {
    /// Checks that the motion and mask agree.
    pub fn validate(&self) -> Result<()> {
        let [batch, frames, _] = self.motion.dims();
        if self.frame_mask.dims() != [batch, frames] {
            return Err(DiffusionError::shape(
                "frame_mask",
                format!("({batch}, {frames})"),
                &self.frame_mask.dims(),
            ));
        }
        Ok(())
    }
}

/// The loss of one batch and what produced it.
#[derive(Clone, Debug)]
pub struct LossOutput {
    /// Mean over the batch of the per-sample masked L2 (the scalar to back-propagate), `(1)`.
    pub loss: Tensor<1>,
    /// Per-sample losses, `(B)`.
    pub per_sample: Tensor<1>,
    /// The sampled diffusion step of each sample.
    pub timesteps: Vec<usize>,
}

/// What one training step draws before the forward: the diffusion step of each sample, x_t and
/// the condition-dropout mask (all from the step's RNG, in this order).
#[derive(Clone, Debug)]
pub struct NoisedBatch {
    /// The sampled diffusion step of each sample.
    pub timesteps: Vec<usize>,
    /// `(B)` the same steps as a tensor.
    pub timestep_tensor: Tensor<1, Int>,
    /// `(B, N, F)` the clean motions noised to their step.
    pub x_t: Tensor<3>,
    /// `(B)` samples whose condition is dropped.
    pub drop_condition: Tensor<1, Bool>,
}

impl NoisedBatch {
    /// Samples `rows` of every part.
    pub fn rows(&self, rows: Range<usize>) -> Self {
        let (start, len) = (rows.start, rows.len());
        Self {
            timesteps: self.timesteps[rows].to_vec(),
            timestep_tensor: self.timestep_tensor.clone().narrow(0, start, len),
            x_t: self.x_t.clone().narrow(0, start, len),
            drop_condition: self.drop_condition.clone().narrow(0, start, len),
        }
    }
}

impl DiffusionBatch {
    /// Samples `rows` of the batch.
    pub fn rows(&self, rows: Range<usize>) -> Self {
        let (start, len) = (rows.start, rows.len());
        Self {
            motion: self.motion.clone().narrow(0, start, len),
            frame_mask: self.frame_mask.clone().narrow(0, start, len),
        }
    }
}

/// Draws t ~ U{0..T−1} and ε, noises x0 to x_t, and drops each sample's condition with
/// probability `cond_drop_prob` (MDM `training_losses`' draws, in its order).
pub fn noise_batch(
    schedule: &NoiseSchedule,
    batch: &DiffusionBatch,
    cond_drop_prob: f64,
    rng: &mut SeededRng,
) -> Result<NoisedBatch> {
    batch.validate()?;
    if !(0.0..=1.0).contains(&cond_drop_prob) {
        return Err(DiffusionError::config(format!(
            "condition dropout must lie in [0, 1], got {cond_drop_prob}"
        )));
    }
    let [b, n, f] = batch.motion.dims();
    let device = batch.motion.device();
    let (timesteps, timestep_tensor) = rng.uniform_int(b, schedule.len(), &device);
    let noise = rng.normal([b, n, f], &device);
    let drop_condition = rng.bernoulli(b, cond_drop_prob, &device);
    let x_t = q_sample(schedule, batch.motion.clone(), &timesteps, noise);
    Ok(NoisedBatch {
        timesteps,
        timestep_tensor,
        x_t,
        drop_condition,
    })
}

/// Per-sample x0 loss of a noised batch: the model's prediction against the clean motion,
/// masked L2 plus `lambda_vel` × [`velocity_l2`].
///
/// # Shapes
/// - `batch.motion`, `noised.x_t`: `(B, N, F)`; `text`: batch B
/// - output: `(B)`
pub fn per_sample_loss<M: Denoiser + ?Sized>(
    model: &M,
    batch: &DiffusionBatch,
    noised: &NoisedBatch,
    text: &TextCondition,
    lambda_vel: f32,
) -> Result<Tensor<1>> {
    let [b, n, _] = batch.motion.dims();
    if text.sentence.dims()[0] != b {
        return Err(DiffusionError::shape(
            "text.sentence",
            format!("({b}, Ds)"),
            &text.sentence.dims(),
        ));
    }
    let predicted = model.denoise(
        noised.x_t.clone(),
        noised.timestep_tensor.clone(),
        text,
        noised.drop_condition.clone(),
        Some(batch.frame_mask.clone()),
    );
    let mut per_sample = masked_l2(
        predicted.clone(),
        batch.motion.clone(),
        batch.frame_mask.clone(),
    );
    if lambda_vel > 0.0 && n >= 2 {
        let velocity = velocity_l2(predicted, batch.motion.clone(), batch.frame_mask.clone());
        per_sample = per_sample + velocity.mul_scalar(lambda_vel);
    }
    Ok(per_sample)
}

/// x0-objective loss (MDM `training_losses` with `predict_xstart`): [`noise_batch`], then
/// [`per_sample_loss`] averaged over the batch. All randomness comes from `rng`.
pub fn diffusion_loss<M: Denoiser + ?Sized>(
    model: &M,
    schedule: &NoiseSchedule,
    batch: &DiffusionBatch,
    text: &TextCondition,
    cond_drop_prob: f64,
    lambda_vel: f32,
    rng: &mut SeededRng,
) -> Result<LossOutput> {
    let noised = noise_batch(schedule, batch, cond_drop_prob, rng)?;
    let per_sample = per_sample_loss(model, batch, &noised, text, lambda_vel)?;
    Ok(LossOutput {
        loss: per_sample.clone().mean(),
        per_sample,
        timesteps: noised.timesteps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    /// f32 round-off on sums of a few dozen terms.
    const F32_TOLERANCE: f32 = 1e-5;

    #[test]
    fn masked_l2_averages_over_valid_frames_and_features() {
        let device = semboost_model::test_device();
        // B=2, N=3, F=2; sample 0 valid frames 0..2, sample 1 only frame 0.
        let a = Tensor::<3>::from_data(
            TensorData::new(
                vec![
                    1.0f32, 2.0, 3.0, 4.0, 100.0, 100.0, 1.0, 1.0, 9.0, 9.0, 9.0, 9.0,
                ],
                [2, 3, 2],
            ),
            &device,
        );
        let b = Tensor::<3>::zeros([2, 3, 2], &device);
        let mask = Tensor::<2, Bool>::from_data(
            TensorData::new(vec![true, true, false, true, false, false], [2, 3]),
            &device,
        );
        let got: Vec<f32> = masked_l2(a, b, mask)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let want = [(1.0 + 4.0 + 9.0 + 16.0) / 4.0, (1.0 + 1.0) / 2.0];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < F32_TOLERANCE, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn velocity_l2_compares_frame_to_frame_steps_of_valid_pairs() {
        let device = semboost_model::test_device();
        // B=1, N=4, F=1: a = 0,1,3,100 and b = 0,0,0,0 with frame 3 padding. Steps of a: 1, 2
        // (the 97 to the padded frame is left out); of b: 0, 0.
        let a = Tensor::<3>::from_data(
            TensorData::new(vec![0.0f32, 1.0, 3.0, 100.0], [1, 4, 1]),
            &device,
        );
        let b = Tensor::<3>::zeros([1, 4, 1], &device);
        let mask = Tensor::<2, Bool>::from_data(
            TensorData::new(vec![true, true, true, false], [1, 4]),
            &device,
        );
        let got = velocity_l2(a.clone(), b, mask.clone()).into_scalar::<f32>();
        assert!((got - (1.0 + 4.0) / 2.0).abs() < F32_TOLERANCE, "{got}");
        // A constant offset has no velocity error.
        let shifted = a.clone().add_scalar(5.0);
        assert_eq!(velocity_l2(a, shifted, mask).into_scalar::<f32>(), 0.0);
    }

    #[test]
    fn masked_l2_of_an_empty_mask_is_zero() {
        let device = semboost_model::test_device();
        let a = Tensor::<3>::ones([1, 2, 3], &device);
        let b = Tensor::<3>::zeros([1, 2, 3], &device);
        let mask =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![false, false], [1, 2]), &device);
        assert_eq!(masked_l2(a, b, mask).into_scalar::<f32>(), 0.0);
    }
}
