//! An evaluator trained on a dataset of our own, with everything needed to use it: the
//! networks ([`T2mEvaluator`] + [`EvaluatorTrainingConfig`]), the dataset's Mean/Std the motions
//! are normalised with (the reference uses the evaluator's own `meta/mean.npy`), and the word
//! features of its text side ([`WordFeatureSpec`]).
//!
//! On disk: a directory with `evaluator.json`, `evaluator.bpk`, `mean.npy`, `std.npy`,
//! `word_features.json`, written into a temporary sibling and renamed into place, so a reader
//! never sees half an evaluator.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::features::Features;
use semboost_motion::io::npy;

use super::evaluator_words::EvaluatorWords;
use super::word_features::WordFeatureSpec;
use crate::error::EvalError;
use crate::evaluator::{
    load_evaluator, save_evaluator, CaptionFeaturizer, EvaluatorError, EvaluatorTrainingConfig,
    T2mEvaluator, POS_TAGS, UNIT_LENGTH,
};
use crate::metrics::Embeddings;

/// Mean file of a saved dataset evaluator.
pub const EVALUATOR_MEAN_FILE: &str = "mean.npy";
/// Std file of a saved dataset evaluator.
pub const EVALUATOR_STD_FILE: &str = "std.npy";
/// Every file of a saved dataset evaluator's directory.
pub const EVALUATOR_FILES: [&str; 5] = [
    crate::evaluator::EVALUATOR_CONFIG_FILE,
    crate::evaluator::EVALUATOR_WEIGHTS_FILE,
    EVALUATOR_MEAN_FILE,
    EVALUATOR_STD_FILE,
    super::word_features::WORD_FEATURES_FILE,
];
/// Clips per evaluator forward when embedding (the protocol's batch size).
pub const EMBED_BATCH: usize = 32;
/// A std at or below this would blow a feature up on normalisation.
pub const MIN_STD: f32 = 1e-8;

/// Checks Mean/Std: `dim` wide, finite, std > [`MIN_STD`].
pub fn check_stats(stats: &FeatureStats, dim: usize, origin: &str) -> Result<(), EvalError> {
    for (name, values) in [("Mean", &stats.mean), ("Std", &stats.std)] {
        if values.len() != dim {
            return Err(EvalError::DimMismatch {
                what: format!("{origin} {name}"),
                got: values.len(),
                expected: dim,
                why: "the evaluator's pose features".into(),
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(EvalError::Config(format!(
                "{origin} {name}[{i}] is not finite"
            )));
        }
    }
    if let Some(i) = stats.std.iter().position(|&s| s <= MIN_STD) {
        return Err(EvalError::Config(format!(
            "{origin} Std[{i}] = {} would divide by ~0",
            stats.std[i]
        )));
    }
    Ok(())
}

/// `(x − mean) / std` of every row.
pub fn normalized(features: &Features, stats: &FeatureStats) -> Vec<f32> {
    let mut out = features.clone();
    stats.normalize(&mut out);
    out.data
}

/// An evaluator trained on a dataset, ready to embed motions and captions.
#[derive(Clone, Debug)]
pub struct DatasetEvaluator {
    /// The networks (inference device).
    pub evaluator: T2mEvaluator,
    /// Their sizes.
    pub config: EvaluatorTrainingConfig,
    /// Mean/Std motions are normalised with.
    pub stats: FeatureStats,
    /// Word features of the text side (hashed for ours, GloVe for the official evaluator).
    pub words: EvaluatorWords,
}

fn missing(path: PathBuf, what: &'static str) -> EvalError {
    EvalError::Evaluator(EvaluatorError::Missing { path, what })
}

impl DatasetEvaluator {
    /// Pose features the evaluator reads (263).
    pub fn pose_dim(&self) -> usize {
        self.config.pose_dim
    }

    /// Co-embedding width.
    pub fn embedding_dim(&self) -> usize {
        self.config.coemb
    }

    /// Checks before training that `dir` may receive an evaluator ([`DatasetEvaluator::save`]'s
    /// rule): absent, or a directory holding only an evaluator's files.
    pub fn check_output_dir(dir: &Path) -> Result<(), EvalError> {
        Ok(semboost_motion::io::check_output_dir(
            dir,
            &EVALUATOR_FILES,
        )?)
    }

    /// Writes the evaluator directory `dir` whole (`semboost_motion::io::write_dir`: a hidden
    /// sibling renamed into place; an existing directory is replaced only when it holds just
    /// what semboost wrote there).
    pub fn save(&self, dir: &Path) -> Result<(), EvalError> {
        self.hashed_words(dir)?;
        semboost_motion::io::write_dir(dir, |staging| self.write_files(staging))
    }

    fn write_files(&self, dir: &Path) -> Result<(), EvalError> {
        save_evaluator(dir, &self.evaluator, &self.config)?;
        let dim = self.stats.mean.len();
        for (file, values) in [
            (EVALUATOR_MEAN_FILE, &self.stats.mean),
            (EVALUATOR_STD_FILE, &self.stats.std),
        ] {
            let path = dir.join(file);
            npy::write_f32(&path, &[dim], values)
                .map_err(|e| EvalError::Config(format!("{}: cannot write: {e}", path.display())))?;
        }
        self.hashed_words(dir)?.save(dir)?;
        Ok(())
    }

    /// The hashed word features a saved evaluator describes; the official evaluator's GloVe
    /// vectors are the reference's files, not something an evaluator directory holds.
    fn hashed_words(&self, dir: &Path) -> Result<&WordFeatureSpec, EvalError> {
        match &self.words {
            EvaluatorWords::Hashed(spec) => Ok(spec),
            EvaluatorWords::Glove(_) => Err(EvalError::Config(format!(
                "{}: an evaluator with GloVe word vectors (the official one) is read from the \
                 reference's files and cannot be saved as a semboost evaluator directory",
                dir.display()
            ))),
        }
    }

    /// Loads a directory written by [`DatasetEvaluator::save`] onto `device`.
    pub fn load(dir: &Path, device: &Device) -> Result<Self, EvalError> {
        if !dir.is_dir() {
            return Err(missing(
                dir.to_path_buf(),
                "the evaluator directory (`semboost evaluator train --out DIR`)",
            ));
        }
        let (evaluator, config) = load_evaluator(dir, device)?;
        let read = |file: &str| -> Result<Vec<f32>, EvalError> {
            let path = dir.join(file);
            if !path.is_file() {
                return Err(missing(path, "the evaluator's feature statistics"));
            }
            let array = npy::read_array(&path)
                .map_err(|e| EvalError::Config(format!("{}: {e}", path.display())))?;
            Ok(array.data)
        };
        let stats = FeatureStats {
            mean: read(EVALUATOR_MEAN_FILE)?,
            std: read(EVALUATOR_STD_FILE)?,
        };
        check_stats(&stats, config.pose_dim, &dir.display().to_string())?;
        let words = EvaluatorWords::Hashed(WordFeatureSpec::load(dir)?);
        if words.dim() != config.d_word {
            return Err(EvalError::DimMismatch {
                what: format!("{} word features", dir.display()),
                got: words.dim(),
                expected: config.d_word,
                why: "evaluator.json's d_word".into(),
            });
        }
        Ok(Self {
            evaluator,
            config,
            stats,
            words,
        })
    }

    /// The word featurizer of the text side.
    pub fn featurizer(&self) -> &EvaluatorWords {
        &self.words
    }

    /// Motion embeddings of raw (denormalised) feature clips, in input order. Each clip is cut
    /// to a multiple of the unit length (4 frames), as the reference crops.
    ///
    /// # Shapes
    /// - `clips`: N clips of `(T_i, pose_dim)`, T_i ≥ 4 → `(N, coemb)`
    pub fn embed_motions(&self, clips: &[&Features], name: &str) -> Result<Embeddings, EvalError> {
        let dim = self.pose_dim();
        let coemb = self.embedding_dim();
        let mut out = vec![0.0f32; clips.len() * coemb];
        for (chunk_index, chunk) in clips.chunks(EMBED_BATCH).enumerate() {
            let mut lens = Vec::with_capacity(chunk.len());
            for (i, clip) in chunk.iter().enumerate() {
                let index = chunk_index * EMBED_BATCH + i;
                if clip.dim != dim {
                    return Err(EvalError::DimMismatch {
                        what: format!("{name} clip {index}"),
                        got: clip.dim,
                        expected: dim,
                        why: "the evaluator's pose features".into(),
                    });
                }
                let len = clip.frames() / UNIT_LENGTH * UNIT_LENGTH;
                if len == 0 {
                    return Err(EvalError::Config(format!(
                        "{name} clip {index}: {} frames, fewer than one {UNIT_LENGTH}-frame unit",
                        clip.frames()
                    )));
                }
                lens.push(len);
            }
            let max_len = lens.iter().copied().max().unwrap_or(UNIT_LENGTH);
            let mut padded = vec![0.0f32; chunk.len() * max_len * dim];
            for (b, (clip, &len)) in chunk.iter().zip(&lens).enumerate() {
                let rows = normalized(clip, &self.stats);
                padded[b * max_len * dim..][..len * dim].copy_from_slice(&rows[..len * dim]);
            }
            let device = self.device();
            let motions = Tensor::<3>::from_data(
                TensorData::new(padded, [chunk.len(), max_len, dim]),
                &device,
            );
            let sorted = self.evaluator.motion_embeddings(motions, &lens)?;
            let rows = tensor_rows(sorted.embeddings)?;
            for (sorted_row, &input_index) in sorted.order.iter().enumerate() {
                let dst = (chunk_index * EMBED_BATCH + input_index) * coemb;
                out[dst..dst + coemb].copy_from_slice(&rows[sorted_row * coemb..][..coemb]);
            }
        }
        Ok(Embeddings::new(name, clips.len(), coemb, out)?)
    }

    /// Text embeddings of captions (`(text, word/POS tokens)`), in input order.
    ///
    /// # Shapes
    /// - `captions`: N → `(N, coemb)`
    pub fn embed_texts(
        &self,
        captions: &[(&str, &[String])],
        name: &str,
    ) -> Result<Embeddings, EvalError> {
        let featurizer = self.featurizer();
        let mut out = Vec::with_capacity(captions.len() * self.embedding_dim());
        let device = self.device();
        for chunk in captions.chunks(EMBED_BATCH) {
            let f = featurizer.featurize(chunk)?;
            let (b, k) = (chunk.len(), f.max_tokens);
            let words = Tensor::<3>::from_data(
                TensorData::new(f.word_embs, [b, k, featurizer.d_word()]),
                &device,
            );
            let pos = Tensor::<3>::from_data(
                TensorData::new(f.pos_onehot, [b, k, POS_TAGS.len()]),
                &device,
            );
            let emb = self.evaluator.text_embeddings(words, pos, &f.cap_lens)?;
            out.extend(tensor_rows(emb)?);
        }
        Ok(Embeddings::new(
            name,
            captions.len(),
            self.embedding_dim(),
            out,
        )?)
    }

    fn device(&self) -> Device {
        self.evaluator
            .text_encoder
            .devices()
            .into_iter()
            .next()
            .unwrap_or_default()
    }
}

fn tensor_rows(t: Tensor<2>) -> Result<Vec<f32>, EvalError> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| EvalError::Evaluator(EvaluatorError::BadInput(format!("read-back: {e:?}"))))
}
