//! Training our own evaluator on a HumanML3D-layout dataset with batches shaped like the
//! reference's evaluator dataset (`Text2MotionDatasetV2.__getitem__` as used by
//! `train_tex_mot_match.py`): a random caption of the sample, the motion cut to a multiple of
//! the unit length (4 frames; one unit shorter with probability ⅓) at a random offset,
//! normalised with the dataset's Mean/Std and zero-padded to `max_motion_length` (196).
//! Samples are drawn in shuffled epochs (the reference's `DataLoader(shuffle=True,
//! drop_last=True)`). Word features come from [`WordFeatureSpec`] (hashed vectors, not
//! GloVe — see [`super::word_features`]).

use std::ops::ControlFlow;
use std::path::Path;

use burn::tensor::Device;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semboost_diffusion::data::crop_window;
use semboost_motion::dataset::{Dataset, FeatureSet, Split};

use super::clips::{EvalSet, EvalSetOptions};
use super::dataset_evaluator::{check_stats, normalized, DatasetEvaluator};
use super::evaluator_words::EvaluatorWords;
use super::word_features::WordFeatureSpec;
use crate::error::EvalError;
use crate::evaluator::{
    CaptionFeaturizer, ContrastiveLosses, EvaluatorBatch, EvaluatorTrainer,
    EvaluatorTrainingConfig, POS_TAGS, UNIT_LENGTH,
};

/// The reference's evaluator batch size (`train_tex_mot_match --batch_size 32`).
pub const DEFAULT_EVALUATOR_BATCH: usize = 32;
/// The reference's padded motion length.
pub const DEFAULT_EVALUATOR_MAX_MOTION_LENGTH: usize = 196;

/// How [`train_evaluator_on_dataset`] draws batches and how long it trains.
#[derive(Clone, Debug)]
pub struct DatasetTrainingOptions {
    /// Split to train on.
    pub split: Split,
    /// Which samples to use.
    pub set: EvalSetOptions,
    /// Pairs per batch (clamped to the number of samples).
    pub batch_size: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Padded length and longest crop.
    pub max_motion_length: usize,
    /// Seed of the sample order, captions and crops.
    pub seed: u64,
}

impl Default for DatasetTrainingOptions {
    fn default() -> Self {
        Self {
            split: Split::Train,
            set: EvalSetOptions::default(),
            batch_size: DEFAULT_EVALUATOR_BATCH,
            steps: 1000,
            max_motion_length: DEFAULT_EVALUATOR_MAX_MOTION_LENGTH,
            seed: 0,
        }
    }
}

/// One finished step.
#[derive(Clone, Copy, Debug)]
pub struct EvaluatorStep {
    /// Steps done (1-based).
    pub step: usize,
    /// Of this many.
    pub total: usize,
    /// The step's losses.
    pub losses: ContrastiveLosses,
}

/// What training produced.
#[derive(Debug)]
pub struct TrainedEvaluator {
    /// The evaluator (inference device) with its statistics and word features.
    pub evaluator: DatasetEvaluator,
    /// Steps actually taken (fewer when the progress callback stopped early).
    pub steps: usize,
    /// Samples trained on.
    pub samples: usize,
    /// Mean total loss over the last [`LOSS_WINDOW`] steps.
    pub final_loss: f32,
}

/// Steps averaged for [`TrainedEvaluator::final_loss`].
pub const LOSS_WINDOW: usize = 20;

/// Trains an evaluator of `sizes` (its `pose_dim`/`d_word` are set here from the data and
/// `words`) on `options.split` of the dataset at `dir`. `device` must be an autodiff device.
/// `progress` sees every step and may stop the run (the evaluator so far is returned).
pub fn train_evaluator_on_dataset(
    dir: &Path,
    mut sizes: EvaluatorTrainingConfig,
    words: WordFeatureSpec,
    options: &DatasetTrainingOptions,
    device: &Device,
    progress: &mut dyn FnMut(EvaluatorStep) -> ControlFlow<()>,
) -> Result<TrainedEvaluator, EvalError> {
    if options.steps == 0 {
        return Err(EvalError::Config(
            "evaluator training needs ≥ 1 step".into(),
        ));
    }
    if options.max_motion_length < UNIT_LENGTH {
        return Err(EvalError::Config(format!(
            "max_motion_length {} is shorter than one {UNIT_LENGTH}-frame unit",
            options.max_motion_length
        )));
    }
    let stats = Dataset::open(dir)?.stats(FeatureSet::Hml263)?;
    let set = EvalSet::load(dir, options.split, &options.set)?;
    let n = set.clips.len();
    if n < 2 {
        return Err(EvalError::TooFewClips {
            what: format!("{} ({:?} split)", dir.display(), options.split),
            have: n,
            need: 2,
            why: "contrastive training pairs each caption with another clip's motion",
        });
    }
    sizes.pose_dim = stats.mean.len();
    sizes.d_word = words.dim();
    sizes.d_pos = POS_TAGS.len();
    check_stats(&stats, sizes.pose_dim, &dir.display().to_string())?;
    let batch_size = options.batch_size.clamp(2, n);
    let featurizer = words.featurizer();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut trainer = EvaluatorTrainer::new(sizes, device);
    let mut order: Vec<usize> = Vec::new();
    let mut recent: Vec<f32> = Vec::new();
    let mut steps = 0;
    for step in 1..=options.steps {
        if order.len() < batch_size {
            order = (0..n).collect();
            order.shuffle(&mut rng);
        }
        let picks: Vec<usize> = order.split_off(order.len() - batch_size);
        let mut captions = Vec::with_capacity(batch_size);
        let mut motions = Vec::with_capacity(batch_size);
        let mut lens = Vec::with_capacity(batch_size);
        for &i in &picks {
            let clip = &set.clips[i];
            let caption = &clip.captions[rng.random_range(0..clip.captions.len())];
            let frames = clip.features.frames();
            let plan = crop_window(frames, UNIT_LENGTH, options.max_motion_length, &mut rng);
            let dim = clip.features.dim;
            let crop = semboost_motion::features::Features {
                dim,
                data: clip.features.data[plan.start * dim..(plan.start + plan.len) * dim].to_vec(),
            };
            captions.push((caption.text.as_str(), caption.tokens.as_slice()));
            motions.push(normalized(&crop, &stats));
            lens.push(plan.len);
        }
        if let Some(&short) = lens.iter().find(|&&l| l < UNIT_LENGTH) {
            return Err(EvalError::Config(format!(
                "a training clip has {short} frames, fewer than one {UNIT_LENGTH}-frame unit"
            )));
        }
        let batch = EvaluatorBatch::from_host(
            featurizer.featurize(&captions)?,
            POS_TAGS.len(),
            &motions,
            lens,
            trainer.config().pose_dim,
            options.max_motion_length,
            device,
        )?;
        let losses = trainer.step(&batch)?;
        steps = step;
        recent.push(losses.total());
        if recent.len() > LOSS_WINDOW {
            recent.remove(0);
        }
        let flow = progress(EvaluatorStep {
            step,
            total: options.steps,
            losses,
        });
        if flow.is_break() {
            break;
        }
    }
    let final_loss = recent.iter().sum::<f32>() / recent.len().max(1) as f32;
    let config = trainer.config().clone();
    Ok(TrainedEvaluator {
        evaluator: DatasetEvaluator {
            evaluator: trainer.into_inference(),
            config,
            stats,
            words: EvaluatorWords::Hashed(words),
        },
        steps,
        samples: n,
        final_loss,
    })
}
