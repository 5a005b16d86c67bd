//! Text → motion with a trained checkpoint: encode the captions with the checkpoint's text
//! encoder (learned or frozen), sample normalised features with a [`Sampler`] (DDPM/DDIM, respaced, guided),
//! denormalise with the checkpoint's Mean/Std and recover joints with
//! [`semboost_enhance::features::recover_joints`] (HumanML3D's `recover_from_ric`, or the 269
//! recovery with its absolute heading).
//!
//! Like MDM's `generate.py`, sampling runs over the model's whole training window with a frame
//! mask and the result is cut to the requested length, so the model sees the layout it was
//! trained on.

use semboost_enhance::limits::MAX_MOTIONS;
use std::ops::ControlFlow;

use burn::tensor::{Bool, Tensor, TensorData};
use glam::Vec3;
use semboost_enhance::io::npy::Features;
use semboost_enhance::skeleton::{FPS, JOINTS};
use semboost_model::text::validate_captions;

use crate::checkpoint::LoadedModel;
use crate::error::{DiffusionError, Result};
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

/// One generated motion.
#[derive(Clone, Debug)]
pub struct GeneratedMotion {
    /// The caption it was generated from.
    pub text: String,
    /// Denormalised features `(T, F)` (T rows = T joint frames after recovery).
    pub features: Features,
    /// Joint positions `(T, 22, 3)`, metres, Y up.
    pub joints: Vec<[Vec3; JOINTS]>,
}

/// Frames of `seconds` at the dataset's 20 fps (rounded).
pub fn frames_for_seconds(seconds: f64) -> Result<usize> {
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(DiffusionError::config(format!(
            "duration must be > 0 s, got {seconds}"
        )));
    }
    Ok((seconds * FPS as f64).round().max(1.0) as usize)
}

impl LoadedModel {
    /// Longest motion this checkpoint generates, in frames (its training window).
    pub fn max_frames(&self) -> usize {
        self.config.data.max_motion_length
    }

    /// Generates one motion of `frames` frames per caption of `texts`, all in one batch
    /// (repeat a caption to get several samples of it: each row gets its own noise).
    /// The same `sampler.seed` gives the same motions on the same backend.
    ///
    /// # Shapes
    /// - `texts`: B captions → B motions of `frames` rows each
    pub fn generate(
        &self,
        texts: &[&str],
        frames: usize,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<GeneratedMotion>> {
        validate_captions(texts).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        if texts.len() > MAX_MOTIONS {
            return Err(DiffusionError::input(format!(
                "{} motions asked for at once; at most {MAX_MOTIONS} (captions × samples) are denoised in one batch",
                texts.len()
            )));
        }
        let window = self.max_frames();
        if frames == 0 || frames > window {
            return Err(DiffusionError::config(format!(
                "length {frames} frames ({:.2} s) is outside 1..={window} frames ({:.2} s), the model's maximum",
                frames as f64 / FPS as f64,
                window as f64 / FPS as f64
            )));
        }
        let schedule = self.config.diffusion.build()?;
        let sampler = Sampler::new(&schedule, sampler.clone())?;
        let condition = self.encode_texts(texts)?;
        let device = condition.sentence.device();
        let b = texts.len();
        let mask: Vec<bool> = (0..b)
            .flat_map(|_| (0..window).map(move |t| t < frames))
            .collect();
        let mask = Tensor::<2, Bool>::from_data(TensorData::new(mask, [b, window]), &device);
        let sample = sampler.sample(&self.model, &condition, window, Some(mask), progress)?;
        let dim = self.stats.mean.len();
        let values: Vec<f32> = sample
            .slice([0..b, 0..frames, 0..dim])
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| DiffusionError::config(format!("sample read-back: {e:?}")))?;
        values
            .chunks_exact(frames * dim)
            .zip(texts)
            .map(|(rows, text)| self.to_motion(text, rows.to_vec()))
            .collect()
    }

    pub(crate) fn to_motion(&self, text: &str, rows: Vec<f32>) -> Result<GeneratedMotion> {
        let mut features = Features {
            dim: self.stats.mean.len(),
            data: rows,
        };
        if let Some(i) = features.data.iter().position(|v| !v.is_finite()) {
            return Err(DiffusionError::config(format!(
                "the sampler produced a non-finite value (row {}) for {text:?}",
                i / features.dim
            )));
        }
        self.stats.denormalize(&mut features);
        let joints = semboost_enhance::features::recover_joints(&features)
            .map_err(|e| DiffusionError::Data(Box::new(e)))?;
        Ok(GeneratedMotion {
            text: text.to_string(),
            features,
            joints,
        })
    }
}
