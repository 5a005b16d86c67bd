//! The loaded training samples ([`MotionData`]) and the batch source over them
//! ([`MotionSource`]).

use std::path::Path;

use burn::tensor::{Bool, Device, Tensor, TensorData};
use rand::Rng;

use semboost_motion::dataset::{Dataset, FeatureSet, FeatureStats};
use semboost_motion::features::Features;

use crate::data::captions::select_captions;
use crate::data::config::DataConfig;
use crate::data::crop::crop_window;
use crate::error::{DiffusionError, Result};
use crate::loss::DiffusionBatch;
use crate::noise::SeededRng;
use crate::train::{BatchSource, ConditionSource};

/// Suffixes of the turned copies `semboost enhance --augment-rotations` writes.
const ROTATED_SUFFIXES: [&str; 3] = ["_rot90", "_rot180", "_rot270"];

/// A std at or below this would blow a feature up on normalisation (HumanML3D's `Std` has no
/// zeros; a degenerate dataset might).
const MIN_STD: f32 = 1e-8;

/// One training sample: normalised features and the captions it may be drawn with.
#[derive(Clone, Debug)]
pub struct MotionSample {
    /// `ID` or `ID#k` (a caption crop).
    pub name: String,
    /// Normalised features `(T, F)`.
    pub features: Features,
    /// Caption texts (at least one).
    pub captions: Vec<String>,
}

/// Every training sample of a dataset split, normalised, with the statistics used.
#[derive(Clone, Debug)]
pub struct MotionData {
    /// Samples sorted by length, as the reference.
    pub samples: Vec<MotionSample>,
    /// Mean/Std the samples were normalised with (what generation denormalises with).
    pub stats: FeatureStats,
    /// `(clip id, reason)` of clips that gave no sample.
    pub skipped: Vec<(String, String)>,
}

fn data_error(e: impl std::error::Error + Send + Sync + 'static) -> DiffusionError {
    DiffusionError::Data(Box::new(e))
}

fn feature_set(dim: usize) -> FeatureSet {
    if dim == semboost_motion::features::FEATURE_DIM_269 {
        FeatureSet::Rot269
    } else {
        FeatureSet::Hml263
    }
}

impl MotionData {
    /// Reads the split of `dir` that `config` names, applies the length filter, the caption
    /// choice and the rotation-copy choice, and normalises.
    pub fn load(dir: &Path, config: &DataConfig) -> Result<Self> {
        config.validate()?;
        let dataset = Dataset::open(dir).map_err(data_error)?;
        let set = feature_set(config.features);
        let training = dataset
            .training_set(config.split.into(), set, &config.filter())
            .map_err(data_error)?;
        let mut raw: Vec<_> = training
            .samples
            .into_iter()
            .filter(|s| {
                config.rotation_augmentation
                    || !ROTATED_SUFFIXES.iter().any(|r| s.clip_id.ends_with(r))
            })
            .collect();
        if let Some(n) = config.max_samples {
            raw.truncate(n);
        }
        if raw.is_empty() {
            return Err(DiffusionError::config(format!(
                "{}: no training sample passes the length filter {}..{} frames ({} clips skipped{})",
                dir.display(),
                config.min_frames,
                config.max_frames_exclusive,
                training.skipped.len(),
                training
                    .skipped
                    .first()
                    .map(|(id, why)| format!(", e.g. {id}: {why}"))
                    .unwrap_or_default()
            )));
        }
        let stats = if config.recompute_stats {
            FeatureStats::from_clips(raw.iter().map(|s| &s.features))
                .ok_or_else(|| DiffusionError::config("cannot compute Mean/Std of no frames"))?
        } else {
            dataset.stats(set).map_err(data_error)?
        };
        check_stats(&stats, config.features, dir)?;
        let samples = raw
            .into_iter()
            .map(|s| {
                let mut features = s.features;
                stats.normalize(&mut features);
                let texts: Vec<String> = s.captions.into_iter().map(|c| c.text).collect();
                MotionSample {
                    name: s.name,
                    features,
                    captions: select_captions(&texts, config.captions),
                }
            })
            .filter(|s| !s.captions.is_empty())
            .collect();
        Ok(Self {
            samples,
            stats,
            skipped: training.skipped,
        })
    }

    /// Every caption of every sample (the learned tokenizer's training text).
    pub fn captions(&self) -> Vec<&str> {
        self.samples
            .iter()
            .flat_map(|s| s.captions.iter().map(String::as_str))
            .collect()
    }

    /// Feature width F.
    pub fn feature_dim(&self) -> usize {
        self.stats.mean.len()
    }
}

fn check_stats(stats: &FeatureStats, dim: usize, dir: &Path) -> Result<()> {
    if stats.mean.len() != dim || stats.std.len() != dim {
        return Err(DiffusionError::config(format!(
            "{}: Mean/Std have {} / {} entries, expected {dim}",
            dir.display(),
            stats.mean.len(),
            stats.std.len()
        )));
    }
    if let Some(i) = stats
        .std
        .iter()
        .position(|s| !(s.is_finite() && *s > MIN_STD))
    {
        return Err(DiffusionError::config(format!(
            "{}: Std[{i}] = {} cannot normalise (must be > {MIN_STD})",
            dir.display(),
            stats.std[i]
        )));
    }
    Ok(())
}

/// Turns the captions of a batch into the model's text condition (token ids for a learned
/// encoder that trains with the denoiser, embeddings for a frozen one).
pub trait CaptionConditioner<M> {
    /// What the train step turns into a [`semboost_model::TextCondition`].
    type Condition: ConditionSource<M> + Sync;

    /// The condition of `captions` (batch B), on `device`.
    fn condition(&self, captions: &[&str], device: &Device) -> Result<Self::Condition>;
}

/// Batches of randomly captioned, randomly cropped, padded samples.
pub struct MotionSource<C> {
    data: MotionData,
    conditioner: C,
    unit_length: usize,
    max_motion_length: usize,
}

impl<C> MotionSource<C> {
    /// A source over `data` cut as `config` says (`unit_length`, `max_motion_length`).
    pub fn new(data: MotionData, conditioner: C, config: &DataConfig) -> Self {
        Self {
            data,
            conditioner,
            unit_length: config.unit_length,
            max_motion_length: config.max_motion_length,
        }
    }

    /// The samples.
    pub fn data(&self) -> &MotionData {
        &self.data
    }

    /// The padded length of every batch.
    pub fn max_motion_length(&self) -> usize {
        self.max_motion_length
    }

    /// Draws caption and crop of each sample in `indices` (caption first, then the crop, as
    /// the reference) and pads. Returns row-major `(B, N, F)` motion, `(B, N)` mask, captions.
    pub fn draw(&self, indices: &[usize], rng: &mut SeededRng) -> (Vec<f32>, Vec<bool>, Vec<&str>) {
        let n = self.max_motion_length;
        let dim = self.data.feature_dim();
        let mut motion = vec![0.0f32; indices.len() * n * dim];
        let mut mask = vec![false; indices.len() * n];
        let mut captions = Vec::with_capacity(indices.len());
        for (b, &i) in indices.iter().enumerate() {
            let sample = &self.data.samples[i];
            let pick = rng.rng().random_range(0..sample.captions.len());
            captions.push(sample.captions[pick].as_str());
            let plan = crop_window(sample.features.frames(), self.unit_length, n, rng.rng());
            let rows = &sample.features.data[plan.start * dim..(plan.start + plan.len) * dim];
            motion[b * n * dim..b * n * dim + rows.len()].copy_from_slice(rows);
            mask[b * n..b * n + plan.len]
                .iter_mut()
                .for_each(|m| *m = true);
        }
        (motion, mask, captions)
    }
}

impl<M, C: CaptionConditioner<M>> BatchSource<M> for MotionSource<C> {
    type Condition = C::Condition;

    fn len(&self) -> usize {
        self.data.samples.len()
    }

    fn batch(
        &mut self,
        indices: &[usize],
        rng: &mut SeededRng,
        device: &Device,
    ) -> Result<(DiffusionBatch, Self::Condition)> {
        let (motion, mask, captions) = self.draw(indices, rng);
        let (b, n, f) = (
            indices.len(),
            self.max_motion_length,
            self.data.feature_dim(),
        );
        let condition = self.conditioner.condition(&captions, device)?;
        let batch = DiffusionBatch {
            motion: Tensor::from_data(TensorData::new(motion, [b, n, f]), device),
            frame_mask: Tensor::<2, Bool>::from_data(TensorData::new(mask, [b, n]), device),
        };
        Ok((batch, condition))
    }
}
