//! Motions to evaluate: anything that turns prompts and lengths into feature clips
//! ([`MotionGenerator`]), and the diffusion checkpoint that does it for `semboost eval`
//! ([`CheckpointGenerator`]).
//!
//! Like MDM's evaluation (`eval_humanml.py`), every sample is generated with the length of its
//! ground-truth crop ([`LoadedModel::generate_features`], the sampling path every door uses).

use std::ops::ControlFlow;

use semboost_diffusion::{LoadedModel, SamplerConfig};
use semboost_motion::features::Features;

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
            let sampler = SamplerConfig {
                seed: seed.wrapping_add(k as u64),
                ..self.sampler.clone()
            };
            let clips = self
                .model
                .generate_features(p, l, &sampler, &mut |_| ControlFlow::Continue(()))
                .map_err(generation_error)?;
            out.extend(clips);
        }
        Ok(out)
    }
}
