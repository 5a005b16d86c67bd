//! The `[data]` table of a training config (unknown keys are rejected).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use semboost_motion::dataset::{Split, TrainFilter};

use crate::data::captions::CaptionChoice;
use crate::error::{DiffusionError, Result};

/// Reference minimum clip length (T2M loader: `min_motion_len = 40`, 24 for KIT).
pub const DEFAULT_MIN_FRAMES: usize = 40;
/// Reference exclusive maximum clip length (`len(motion) >= 200` is dropped).
pub const DEFAULT_MAX_FRAMES_EXCLUSIVE: usize = 200;
/// Reference crop unit (`unit_length = 4`).
pub const DEFAULT_UNIT_LENGTH: usize = 4;
/// Reference padded length (`max_motion_length = 196`).
pub const DEFAULT_MAX_MOTION_LENGTH: usize = 196;

/// Which split file lists the training clips.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SplitName {
    /// `train.txt`.
    #[default]
    Train,
    /// `val.txt`.
    Val,
    /// `test.txt`.
    Test,
    /// `all.txt`.
    All,
}

impl From<SplitName> for Split {
    fn from(s: SplitName) -> Self {
        match s {
            SplitName::Train => Split::Train,
            SplitName::Val => Split::Val,
            SplitName::Test => Split::Test,
            SplitName::All => Split::All,
        }
    }
}

/// Generate the embedded procedural dataset (`semboost synth`) instead of reading `dir`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthSource {
    /// Number of clips.
    pub clips: usize,
    /// Generator seed.
    #[serde(default)]
    pub seed: u64,
    /// Run Semantic Enhancement over the generated captions.
    #[serde(default = "yes")]
    pub enhance: bool,
    /// Also write 90°/180°/270° turned copies with their own captions (with `enhance`).
    #[serde(default)]
    pub augment_rotations: bool,
    /// Program distribution: `"full"` (HumanML3D-like, up to 199 frames), `"demo"` (the demo
    /// vocabulary), `"everyday"` (everyday prompts: sit, crouch, circle, … with richer wordings)
    /// or `"compass"` (everyday with travel paths and left-forearm poses, issue #37), all but
    /// the first with every clip within `[data] max_motion_length` frames.
    #[serde(default)]
    pub mix: SynthMix,
}

/// Which program distribution `[data] synth` draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SynthMix {
    /// [`semboost_synth::Mix::Full`].
    #[default]
    Full,
    /// [`semboost_synth::Mix::Demo`] with the window `max_frames`.
    Demo,
    /// [`semboost_synth::Mix::Everyday`] with the window `max_frames`.
    Everyday,
    /// [`semboost_synth::Mix::Compass`] with the window `max_frames` (issue #37).
    Compass,
}

impl SynthMix {
    /// The generator's mix for clips of at most `max_frames` frames.
    pub fn for_window(self, max_frames: usize) -> semboost_synth::Mix {
        match self {
            SynthMix::Full => semboost_synth::Mix::Full,
            SynthMix::Demo => semboost_synth::Mix::Demo { max_frames },
            SynthMix::Everyday => semboost_synth::Mix::Everyday { max_frames },
            SynthMix::Compass => semboost_synth::Mix::Compass { max_frames },
        }
    }
}

fn yes() -> bool {
    true
}

/// Where the training motions come from and how they are cut.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// A HumanML3D-layout directory (relative paths are relative to the config file).
    #[serde(default)]
    pub dir: Option<PathBuf>,
    /// Or: generate the embedded dataset into the run directory.
    #[serde(default)]
    pub synth: Option<SynthSource>,
    /// Split file to train on.
    #[serde(default)]
    pub split: SplitName,
    /// Caption pool.
    #[serde(default)]
    pub captions: CaptionChoice,
    /// 263 (HumanML3D) or 269 (with joint rotations) features.
    #[serde(default = "default_features")]
    pub features: usize,
    /// Train on the `ID_rot90/180/270` copies that `enhance --augment-rotations` wrote (their
    /// captions carry the turned compass words); `false` keeps only the source clips.
    #[serde(default)]
    pub rotation_augmentation: bool,
    /// Shortest clip kept.
    #[serde(default = "default_min_frames")]
    pub min_frames: usize,
    /// Clips must be shorter than this.
    #[serde(default = "default_max_frames_exclusive")]
    pub max_frames_exclusive: usize,
    /// Crop lengths are multiples of this.
    #[serde(default = "default_unit_length")]
    pub unit_length: usize,
    /// Padded length of every batch (≤ the model's window).
    #[serde(default = "default_max_motion_length")]
    pub max_motion_length: usize,
    /// Use only the first N samples (after the reference's length sort) — for smoke runs.
    #[serde(default)]
    pub max_samples: Option<usize>,
    /// Recompute Mean/Std over the training samples instead of reading the dataset's files
    /// (needed for 269 features of a rotation-augmented copy).
    #[serde(default)]
    pub recompute_stats: bool,
}

fn default_features() -> usize {
    semboost_motion::features::FEATURE_DIM_263
}
fn default_min_frames() -> usize {
    DEFAULT_MIN_FRAMES
}
fn default_max_frames_exclusive() -> usize {
    DEFAULT_MAX_FRAMES_EXCLUSIVE
}
fn default_unit_length() -> usize {
    DEFAULT_UNIT_LENGTH
}
fn default_max_motion_length() -> usize {
    DEFAULT_MAX_MOTION_LENGTH
}

impl DataConfig {
    /// A config reading `dir` with every reference default.
    pub fn from_dir(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: Some(dir.into()),
            synth: None,
            split: SplitName::Train,
            captions: CaptionChoice::All,
            features: default_features(),
            rotation_augmentation: false,
            min_frames: DEFAULT_MIN_FRAMES,
            max_frames_exclusive: DEFAULT_MAX_FRAMES_EXCLUSIVE,
            unit_length: DEFAULT_UNIT_LENGTH,
            max_motion_length: DEFAULT_MAX_MOTION_LENGTH,
            max_samples: None,
            recompute_stats: false,
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let problem = if self.dir.is_some() == self.synth.is_some() {
            Some("[data] needs exactly one of `dir` and `synth`".to_string())
        } else if self.features != 263 && self.features != 269 {
            Some(format!(
                "[data] features must be 263 or 269, got {}",
                self.features
            ))
        } else if self.unit_length == 0 || self.max_motion_length == 0 {
            Some("[data] unit_length and max_motion_length must be ≥ 1".to_string())
        } else if self.min_frames >= self.max_frames_exclusive {
            Some(format!(
                "[data] min_frames {} must be below max_frames_exclusive {}",
                self.min_frames, self.max_frames_exclusive
            ))
        } else if self.max_samples == Some(0) {
            Some("[data] max_samples must be ≥ 1".to_string())
        } else {
            None
        };
        problem.map_or(Ok(()), |p| Err(DiffusionError::config(p)))
    }

    /// The reference's length filter with these bounds.
    pub fn filter(&self) -> TrainFilter {
        TrainFilter {
            min_frames: self.min_frames,
            max_frames_exclusive: self.max_frames_exclusive,
            ..TrainFilter::default()
        }
    }
}
