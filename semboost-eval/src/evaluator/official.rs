//! Loading the official T2M evaluator of EricGuo5513/text-to-motion for users who have it:
//! `checkpoints/t2m/text_mot_match/model/finest.tar` (a `torch.save` dict with the state_dicts
//! `movement_encoder`, `motion_encoder`, `text_encoder`), the evaluator's feature statistics
//! `checkpoints/t2m/Comp_v6_KLD01/meta/{mean,std}.npy`, and the GloVe files
//! `glove/our_vab_{data.npy,words.pkl,idx.pkl}`. Nothing here downloads anything.

use super::{read_npy_f32, EvaluatorError, T2mEvaluator, TensorMap, WordVectorizer, POS_TAGS};
use burn::tensor::Device;
use std::path::{Path, PathBuf};

/// State_dict keys inside `finest.tar`.
pub const CHECKPOINT_KEYS: [&str; 3] = ["movement_encoder", "motion_encoder", "text_encoder"];
/// File-name prefix of the reference's GloVe files.
pub const GLOVE_PREFIX: &str = "our_vab";

/// Per-feature mean and std the evaluator's inputs are normalised with.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureNormalization {
    /// `(F)` means.
    pub mean: Vec<f32>,
    /// `(F)` standard deviations, all finite and positive.
    pub std: Vec<f32>,
}

impl FeatureNormalization {
    /// Reads `mean.npy` and `std.npy` (each `(F)`), checking they match and std > 0.
    pub fn load(mean_path: &Path, std_path: &Path) -> Result<Self, EvaluatorError> {
        let (mean_shape, mean) = read_npy_f32(mean_path)?;
        let (std_shape, std) = read_npy_f32(std_path)?;
        if mean_shape.len() != 1 || mean_shape != std_shape {
            return Err(EvaluatorError::malformed(
                std_path.display().to_string(),
                format!("mean shape {mean_shape:?} and std shape {std_shape:?} must both be (F)"),
            ));
        }
        if let Some(i) = std.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(EvaluatorError::malformed(
                std_path.display().to_string(),
                format!("std[{i}] = {} is not a positive finite number", std[i]),
            ));
        }
        Ok(Self { mean, std })
    }

    /// Feature width.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Normalises `(T, F)` row-major features in place: `(x − mean) / std`.
    pub fn normalize(&self, features: &mut [f32]) {
        for row in features.chunks_exact_mut(self.dim()) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = (*x - m) / s;
            }
        }
    }
}

/// Where the official files are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OfficialEvaluatorFiles {
    /// `finest.tar`.
    pub checkpoint: PathBuf,
    /// Evaluator `mean.npy`.
    pub mean: PathBuf,
    /// Evaluator `std.npy`.
    pub std: PathBuf,
    /// Folder with `our_vab_*`.
    pub glove_dir: PathBuf,
}

fn first_existing(candidates: &[PathBuf], what: &'static str) -> Result<PathBuf, EvaluatorError> {
    candidates
        .iter()
        .find(|p| p.exists())
        .cloned()
        .ok_or_else(|| EvaluatorError::Missing {
            path: candidates[0].clone(),
            what,
        })
}

/// Where the reference keeps the checkpoint, relative to `checkpoints/t2m`.
const CHECKPOINT_IN_LAYOUT: &str = "text_mot_match/model/finest.tar";
/// Where the reference keeps the evaluator's statistics, relative to `checkpoints/t2m`.
const META_IN_LAYOUT: &str = "Comp_v6_KLD01/meta";

impl OfficialEvaluatorFiles {
    /// Whether `root` looks like the reference's evaluator folder (`checkpoints/t2m` or a flat
    /// folder with `finest.tar`), as opposed to an evaluator `semboost evaluator train` wrote.
    pub fn looks_official(root: &Path) -> bool {
        root.join(CHECKPOINT_IN_LAYOUT).exists()
            || root.join("finest.tar").exists()
            || root.join("text_mot_match").is_dir()
            || root.join(META_IN_LAYOUT).is_dir()
    }

    /// Finds the files under `root`, accepting the reference's `checkpoints/t2m` layout
    /// (`text_mot_match/model/finest.tar`, `Comp_v6_KLD01/meta/*.npy`, `glove/` beside or
    /// inside) or a flat folder (`finest.tar`, `mean.npy`, `std.npy`, `our_vab_*`).
    pub fn locate(root: &Path) -> Result<Self, EvaluatorError> {
        Self::locate_with_glove(root, None)
    }

    /// [`Self::locate`], with the GloVe folder given explicitly when `glove_dir` is set (it
    /// must then hold `our_vab_data.npy`, `our_vab_words.pkl`, `our_vab_idx.pkl`).
    pub fn locate_with_glove(
        root: &Path,
        glove_dir: Option<&Path>,
    ) -> Result<Self, EvaluatorError> {
        let checkpoint = first_existing(
            &[root.join(CHECKPOINT_IN_LAYOUT), root.join("finest.tar")],
            "the official evaluator checkpoint (checkpoints/t2m/text_mot_match/model/finest.tar)",
        )?;
        let meta = |name: &str| {
            [
                root.join(META_IN_LAYOUT).join(name),
                root.join("meta").join(name),
                root.join(name),
            ]
        };
        let mean = first_existing(
            &meta("mean.npy"),
            "the evaluator's mean.npy (checkpoints/t2m/Comp_v6_KLD01/meta/mean.npy)",
        )?;
        let std = first_existing(
            &meta("std.npy"),
            "the evaluator's std.npy (checkpoints/t2m/Comp_v6_KLD01/meta/std.npy)",
        )?;
        let glove_dir = match glove_dir {
            Some(dir) => dir.to_path_buf(),
            None => find_glove(root)?,
        };
        Ok(Self {
            checkpoint,
            mean,
            std,
            glove_dir,
        })
    }
}

/// The GloVe folder beside the reference's `checkpoints/` (`../../glove` of `checkpoints/t2m`),
/// inside `root`, or `root` itself.
fn find_glove(root: &Path) -> Result<PathBuf, EvaluatorError> {
    let glove_file = format!("{GLOVE_PREFIX}_data.npy");
    [
        root.join("glove"),
        root.join("../../glove"),
        root.to_path_buf(),
    ]
    .into_iter()
    .find(|d| d.join(&glove_file).exists())
    .ok_or_else(|| EvaluatorError::Missing {
        path: root.join("../../glove").join(&glove_file),
        what: "the reference's GloVe vectors (text-to-motion's glove/our_vab_data.npy; \
               give its folder with --glove)",
    })
}

/// The official evaluator with everything it needs to embed raw features and captions.
#[derive(Debug)]
pub struct OfficialEvaluator {
    /// The networks.
    pub evaluator: T2mEvaluator,
    /// Feature statistics for its inputs.
    pub normalization: FeatureNormalization,
    /// GloVe word vectors.
    pub words: WordVectorizer,
}

impl T2mEvaluator {
    /// Loads `finest.tar` (the three state_dicts, read in one pass; the trainer's optimizer
    /// states, `epoch` and `iter` are skipped), sizes inferred and every tensor checked.
    pub fn load_official_checkpoint(path: &Path, device: &Device) -> Result<Self, EvaluatorError> {
        let [movement, motion, text] = TensorMap::from_pytorch_keys(path, CHECKPOINT_KEYS)?;
        Self::from_tensor_maps(movement, motion, text, device)
    }
}

impl OfficialEvaluator {
    /// Loads every official file.
    pub fn load(files: &OfficialEvaluatorFiles, device: &Device) -> Result<Self, EvaluatorError> {
        let evaluator = T2mEvaluator::load_official_checkpoint(&files.checkpoint, device)?;
        let normalization = FeatureNormalization::load(&files.mean, &files.std)?;
        if normalization.dim() != evaluator.pose_dim() {
            return Err(EvaluatorError::malformed(
                files.mean.display().to_string(),
                format!(
                    "{} features, but the evaluator reads {}",
                    normalization.dim(),
                    evaluator.pose_dim()
                ),
            ));
        }
        if evaluator.text_encoder.d_pos() != POS_TAGS.len() {
            return Err(EvaluatorError::malformed(
                files.checkpoint.display().to_string(),
                format!(
                    "the text encoder reads {}-wide POS one-hots; the reference's tag set has {}",
                    evaluator.text_encoder.d_pos(),
                    POS_TAGS.len()
                ),
            ));
        }
        let words = WordVectorizer::load(&files.glove_dir, GLOVE_PREFIX)?;
        if words.dim() != evaluator.text_encoder.d_word() {
            return Err(EvaluatorError::malformed(
                files.glove_dir.display().to_string(),
                format!(
                    "word vectors are {}-wide, the text encoder reads {}",
                    words.dim(),
                    evaluator.text_encoder.d_word()
                ),
            ));
        }
        Ok(Self {
            evaluator,
            normalization,
            words,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absent_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let err = OfficialEvaluatorFiles::locate(dir.path()).unwrap_err();
        assert!(err.to_string().contains("finest.tar"), "{err}");
        let err = T2mEvaluator::load_official_checkpoint(
            &dir.path().join("finest.tar"),
            &semboost_model::test_device(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("not found"), "{err}");
    }

    #[test]
    fn malformed_checkpoint_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("finest.tar");
        std::fs::write(&path, b"not a pickle at all").unwrap();
        assert!(
            T2mEvaluator::load_official_checkpoint(&path, &semboost_model::test_device()).is_err()
        );
    }
}
