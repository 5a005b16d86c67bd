//! [`LoadedModel::edit`]: in-betweening and body-part editing with a checkpoint (the
//! algorithm and its reference are [`crate::edit`]'s). The result is what the mask keeps plus
//! the regenerated rest, never cleaned up.

use std::ops::ControlFlow;

use semboost_model::text::validate_captions;
use semboost_motion::features::Features;

use super::{GeneratedMotion, LoadedModel};
use crate::edit::edit_sample;
use crate::error::{DiffusionError, Result};
use crate::inpaint::KeepMask;
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

impl LoadedModel {
    /// Regenerates what `keep` leaves free of `known` (denormalised features of this
    /// checkpoint's width, at most its window long) from `text`. Everything is validated first;
    /// the same `sampler.seed` gives the same motion on the same backend.
    ///
    /// # Shapes
    /// - `known`: `(T, F)` with F = the checkpoint's width, T ≤ its window; `keep`: `(T, F)`
    /// - output: T rows
    pub fn edit(
        &self,
        known: &Features,
        keep: &KeepMask,
        text: &str,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion> {
        validate_captions(&[text]).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        self.check_edit_input(known, keep)?;
        keep.check_useful()?;
        let schedule = self.config.diffusion.build()?;
        let sampler = Sampler::new(&schedule, sampler.clone())?;
        let condition = self.encode_texts(&[text])?;
        let mut normalised = known.clone();
        self.stats.normalize(&mut normalised);
        let rows = edit_sample(
            &self.model,
            &sampler,
            &condition,
            &normalised.data,
            keep,
            progress,
        )?;
        self.to_motion(text, rows)
    }

    /// The input's width is the checkpoint's and its length fits the window.
    pub fn check_edit_input(&self, known: &Features, keep: &KeepMask) -> Result<()> {
        let dim = self.stats.mean.len();
        if known.dim != dim {
            return Err(DiffusionError::input(format!(
                "the input has {}-wide features but this checkpoint's are {dim} wide",
                known.dim
            )));
        }
        let (frames, window) = (known.frames(), self.max_frames());
        if frames == 0 || frames > window {
            return Err(DiffusionError::input(format!(
                "the input has {frames} frames; this checkpoint edits 1..={window} frames (its window)"
            )));
        }
        if keep.frames() != frames || keep.dim() != dim {
            return Err(DiffusionError::input(format!(
                "keep mask is {}×{}, the input {frames}×{dim}",
                keep.frames(),
                keep.dim()
            )));
        }
        Ok(())
    }
}
