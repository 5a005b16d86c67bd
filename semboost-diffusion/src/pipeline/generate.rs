//! Text → motion with a trained checkpoint: encode the captions with the checkpoint's text
//! encoder (learned or frozen), sample normalised features with a [`Sampler`] (DDPM/DDIM, respaced, guided),
//! denormalise with the checkpoint's Mean/Std and recover joints with
//! [`semboost_motion::features::recover_joints`] (HumanML3D's `recover_from_ric`, or the 269
//! recovery with its absolute heading).
//!
//! Like MDM's `generate.py`, sampling runs over the model's whole training window with a frame
//! mask and the result is cut to the requested length, so the model sees the layout it was
//! trained on.

use semboost_motion::limits::{MAX_ABS_COORD_M, MAX_MOTIONS};
use std::ops::ControlFlow;

use burn::tensor::{Bool, Tensor, TensorData};
use glam::Vec3;
use semboost_model::text::validate_captions;
use semboost_motion::features::Features;
use semboost_motion::skeleton::{FPS, JOINTS};

use super::LoadedModel;
use crate::error::{DiffusionError, Result};
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

/// One generated motion (its joints cleaned up when [`LoadedModel::cleanup`] is set).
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
    crate::sampling::seconds_to_frames(seconds)
        .ok_or_else(|| DiffusionError::config(format!("duration must be > 0 s, got {seconds}")))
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
        let lengths = vec![frames; texts.len()];
        self.sample_rows(texts, &lengths, sampler, progress)?
            .into_iter()
            .zip(texts)
            .map(|(rows, text)| {
                let mut motion = self.to_motion(text, rows)?;
                self.clean_up(&mut motion);
                Ok(motion)
            })
            .collect()
    }

    /// Denormalised features, `lengths[i]` rows for `texts[i]`, all in one batch over the
    /// model's window with a per-sample frame mask (as MDM's `eval_humanml.py` generates each
    /// sample with the length of its ground-truth crop). What [`LoadedModel::generate`] recovers
    /// joints from; `semboost eval` scores these directly.
    ///
    /// # Shapes
    /// - `texts`, `lengths`: B each → B clips of `(lengths[i], F)`
    pub fn generate_features(
        &self,
        texts: &[&str],
        lengths: &[usize],
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<Features>> {
        let rows = self.sample_rows(texts, lengths, sampler, progress)?;
        rows.into_iter()
            .zip(texts)
            .map(|(rows, text)| self.denormalized(text, rows))
            .collect()
    }

    /// The normalised rows of one batch, each cut to its length.
    fn sample_rows(
        &self,
        texts: &[&str],
        lengths: &[usize],
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<Vec<f32>>> {
        let window = self.max_frames();
        if texts.len() != lengths.len() {
            return Err(DiffusionError::input(format!(
                "{} captions but {} lengths",
                texts.len(),
                lengths.len()
            )));
        }
        if let Some(&frames) = lengths.iter().find(|&&l| l == 0 || l > window) {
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
        let mask: Vec<bool> = lengths
            .iter()
            .flat_map(|&len| (0..window).map(move |t| t < len))
            .collect();
        let mask = Tensor::<2, Bool>::from_data(TensorData::new(mask, [b, window]), &device);
        let sample = sampler.sample(&self.model, &condition, window, Some(mask), progress)?;
        let dim = self.stats.mean.len();
        let values: Vec<f32> = sample
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| DiffusionError::config(format!("sample read-back: {e:?}")))?;
        Ok(values
            .chunks_exact(window * dim)
            .zip(lengths)
            .map(|(rows, &len)| rows[..len * dim].to_vec())
            .collect())
    }

    /// [`LoadedModel::cleanup`] on a generated motion's joints (its features stay the model's).
    pub(crate) fn clean_up(&self, motion: &mut GeneratedMotion) {
        if let Some(config) = &self.cleanup {
            semboost_motion::cleanup::clean_up(&mut motion.joints, config);
        }
    }

    pub(crate) fn to_motion(&self, text: &str, rows: Vec<f32>) -> Result<GeneratedMotion> {
        let features = self.denormalized(text, rows)?;
        let joints = semboost_motion::features::recover_joints(&features)
            .map_err(|e| DiffusionError::Data(Box::new(e)))?;
        self.check_in_box(text, &joints)?;
        Ok(GeneratedMotion {
            text: text.to_string(),
            features,
            joints,
        })
    }

    /// A sampler's output is a few units; beyond the box the statistics are in another unit or
    /// corrupt, and every writer would turn it into nonsense (issue #39).
    pub(crate) fn check_in_box(&self, text: &str, joints: &[[Vec3; JOINTS]]) -> Result<()> {
        match joints.iter().position(|f| {
            f.iter()
                .any(|p| !(p.abs().max_element() <= MAX_ABS_COORD_M))
        }) {
            Some(t) => Err(DiffusionError::checkpoint(
                self.dir.join(crate::checkpoint::STD_FILE),
                format!(
                    "the motion of {text:?} leaves the ±{MAX_ABS_COORD_M} m box at frame {t} once denormalised: check the checkpoint's mean.npy and std.npy"
                ),
            )),
            None => Ok(()),
        }
    }

    /// Normalised rows of `text`'s sample as denormalised features; a non-finite value is an
    /// error naming the row.
    pub(crate) fn denormalized(&self, text: &str, rows: Vec<f32>) -> Result<Features> {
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
        Ok(features)
    }
}
