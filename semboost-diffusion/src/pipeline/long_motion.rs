//! [`LoadedModel::generate_long`]: one continuous motion through several captions with
//! DoubleTake (the algorithm and its reference are [`crate::long_motion`]'s).

use std::ops::ControlFlow;

use semboost_model::text::validate_captions;

use super::LoadedModel;
use crate::error::{DiffusionError, Result};
use crate::long_motion::{double_take_sample, DoubleTake, LongMotion, LongPlan, SegmentSpan};
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

impl LoadedModel {
    /// One continuous motion through `segments` (caption, frames) in order, with DoubleTake.
    /// Limits are checked before any work ([`LongPlan::new`]); the same `sampler.seed` gives
    /// the same motion on the same backend.
    ///
    /// # Shapes
    /// - `segments`: n captions → one motion of Σ frames − (n − 1)·handshake rows
    pub fn generate_long(
        &self,
        segments: &[(&str, usize)],
        double_take: DoubleTake,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<LongMotion> {
        let texts: Vec<&str> = segments.iter().map(|s| s.0).collect();
        let lengths: Vec<usize> = segments.iter().map(|s| s.1).collect();
        validate_captions(&texts).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        let plan = LongPlan::new(&lengths, double_take, self.max_frames())?;
        let schedule = self.config.diffusion.build()?;
        let sampler = Sampler::new(&schedule, sampler.clone())?;
        let condition = self.encode_texts(&texts)?;
        let sampled = double_take_sample(&self.model, &sampler, &condition, &plan, progress)?;
        let mut motion = self.to_motion(&texts.join(" | "), sampled.rows)?;
        self.clean_up(&mut motion);
        let segments = plan
            .segments()
            .into_iter()
            .zip(&texts)
            .map(|(r, t)| SegmentSpan {
                text: t.to_string(),
                start: r.start,
                end: r.end,
            })
            .collect();
        Ok(LongMotion {
            motion,
            segments,
            seams: plan.seams(),
            double_take,
            second_take_kept: sampled.second_take_kept,
        })
    }
}
