//! Motions to evaluate: anything that turns prompts and lengths into feature clips
//! ([`MotionGenerator`]), and the diffusion checkpoint that does it for `semboost eval`
//! ([`CheckpointGenerator`]).
//!
//! Like MDM's evaluation (`eval_humanml.py`), every sample is generated with the length of its
//! ground-truth crop: the batch runs over the model's whole window with a per-sample frame
//! mask, and each motion is cut to its own length.

use std::ops::ControlFlow;

use burn::tensor::{Bool, Tensor, TensorData};
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::{Sampler, SamplerConfig};
use semboost_enhance::io::npy::Features;

use crate::error::EvalError;

/// Produces one motion per (prompt, length).
pub trait MotionGenerator {
    /// Longest motion it can make, in frames.
    fn max_frames(&self) -> usize;

    /// Features it produces (263 or 269).
    fn feature_dim(&self) -> usize;

    /// Denormalised feature clips, `lengths[i]` rows for `prompts[i]`; `seed` fixes the noise.
    ///
    /// # Shapes
    /// - `prompts`, `lengths`: B each → B clips of `(lengths[i], feature_dim)`
    fn generate(
        &self,
        prompts: &[&str],
        lengths: &[usize],
        seed: u64,
    ) -> Result<Vec<Features>, EvalError>;
}

/// A trained checkpoint sampled with a fixed sampler (DDIM/DDPM, steps, guidance).
pub struct CheckpointGenerator<'a> {
    /// The checkpoint.
    pub model: &'a LoadedModel,
    /// The sampler; its seed is replaced per call.
    pub sampler: SamplerConfig,
    /// Motions per sampler run (each guided step runs 2× this many rows).
    pub batch_size: usize,
}

fn generation_error(e: impl std::fmt::Display) -> EvalError {
    EvalError::Generation(e.to_string())
}

impl CheckpointGenerator<'_> {
    fn generate_chunk(
        &self,
        prompts: &[&str],
        lengths: &[usize],
        seed: u64,
    ) -> Result<Vec<Features>, EvalError> {
        let model = self.model;
        let window = model.max_frames();
        if let Some(&bad) = lengths.iter().find(|&&l| l == 0 || l > window) {
            return Err(EvalError::Config(format!(
                "length {bad} frames is outside 1..={window}, the window of {}",
                model.dir.display()
            )));
        }
        let schedule = model.config.diffusion.build().map_err(generation_error)?;
        let sampler = Sampler::new(
            &schedule,
            SamplerConfig {
                seed,
                ..self.sampler.clone()
            },
        )
        .map_err(generation_error)?;
        // `encode_texts` covers both the learned encoder and frozen CLIP/MiniLM checkpoints.
        let condition = model.encode_texts(prompts).map_err(generation_error)?;
        let device = condition.sentence.device();
        let b = prompts.len();
        let mask: Vec<bool> = lengths
            .iter()
            .flat_map(|&len| (0..window).map(move |t| t < len))
            .collect();
        let mask = Tensor::<2, Bool>::from_data(TensorData::new(mask, [b, window]), &device);
        let sample = sampler
            .sample(&model.model, &condition, window, Some(mask), &mut |_| {
                ControlFlow::Continue(())
            })
            .map_err(generation_error)?;
        let dim = self.feature_dim();
        let values: Vec<f32> = sample
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .map_err(|e| generation_error(format!("sample read-back: {e:?}")))?;
        values
            .chunks_exact(window * dim)
            .zip(lengths)
            .zip(prompts)
            .map(|((rows, &len), prompt)| {
                let mut features = Features {
                    dim,
                    data: rows[..len * dim].to_vec(),
                };
                if features.data.iter().any(|v| !v.is_finite()) {
                    return Err(EvalError::Generation(format!(
                        "the sampler produced a non-finite value for {prompt:?}"
                    )));
                }
                model.stats.denormalize(&mut features);
                Ok(features)
            })
            .collect()
    }
}

impl MotionGenerator for CheckpointGenerator<'_> {
    fn max_frames(&self) -> usize {
        self.model.max_frames()
    }

    fn feature_dim(&self) -> usize {
        self.model.stats.mean.len()
    }

    fn generate(
        &self,
        prompts: &[&str],
        lengths: &[usize],
        seed: u64,
    ) -> Result<Vec<Features>, EvalError> {
        if prompts.len() != lengths.len() {
            return Err(EvalError::Config(format!(
                "{} prompts but {} lengths",
                prompts.len(),
                lengths.len()
            )));
        }
        let batch = self.batch_size.max(1);
        let mut out = Vec::with_capacity(prompts.len());
        for (k, (p, l)) in prompts.chunks(batch).zip(lengths.chunks(batch)).enumerate() {
            out.extend(self.generate_chunk(p, l, seed.wrapping_add(k as u64))?);
        }
        Ok(out)
    }
}
