//! Reads a HumanML3D-layout directory, including the train-time sample list of the reference
//! loader (T2M `Text2MotionDatasetV2`, also used by MDM): clips with 40 ≤ frames < 200, every
//! whole-clip caption attached to the clip, and every timed caption turned into its own sample
//! cropped at `int(start·20) .. int(end·20)` that must itself satisfy the length rule.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};

use super::caption::{parse_captions, Caption};
use super::error::DatasetError;
use super::layout::{DatasetLayout, FeatureSet, Split};
use super::stats::FeatureStats;
use crate::features::Features;
use crate::io::motion_npy;
use crate::io::npy;
use crate::skeleton::JOINTS;

/// The reference's length rule and frame rate for caption crops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainFilter {
    /// Shortest accepted motion in frames (reference: 40 for HumanML3D).
    pub min_frames: usize,
    /// Motions must be strictly shorter than this (reference: 200).
    pub max_frames_exclusive: usize,
    /// Frames per second used to turn caption times into frame indices (20).
    pub fps: f64,
}

impl Default for TrainFilter {
    fn default() -> Self {
        Self {
            min_frames: 40,
            max_frames_exclusive: 200,
            fps: 20.0,
        }
    }
}

impl TrainFilter {
    pub fn accepts(&self, frames: usize) -> bool {
        frames >= self.min_frames && frames < self.max_frames_exclusive
    }
}

/// One training sample: a whole clip with its whole-clip captions, or a caption crop.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSample {
    /// `ID` for a whole clip, `ID#k` for the crop of caption line k (the reference draws a random
    /// letter prefix instead; a deterministic name keeps runs reproducible).
    pub name: String,
    /// The clip the sample comes from.
    pub clip_id: String,
    /// First feature row of the sample inside the clip.
    pub start_frame: usize,
    pub features: Features,
    pub captions: Vec<Caption>,
}

/// The samples of a split and the clips the filter or a read error left out.
#[derive(Debug, Clone, Default)]
pub struct TrainingSet {
    /// Sorted by length (stable), like the reference.
    pub samples: Vec<TrainSample>,
    /// `(clip id, reason)` for every clip that produced no sample.
    pub skipped: Vec<(String, String)>,
}

/// A dataset directory opened for reading.
#[derive(Debug, Clone)]
pub struct Dataset {
    layout: DatasetLayout,
}

impl Dataset {
    /// Opens `root`, which must be a directory.
    pub fn open(root: impl Into<PathBuf>) -> Result<Self, DatasetError> {
        let layout = DatasetLayout::new(root);
        if !layout.root.is_dir() {
            return Err(DatasetError::invalid(&layout.root, "not a directory"));
        }
        Ok(Self { layout })
    }

    pub fn layout(&self) -> &DatasetLayout {
        &self.layout
    }

    /// The ids of a split file (blank lines skipped, whitespace trimmed).
    pub fn split_ids(&self, split: Split) -> Result<Vec<String>, DatasetError> {
        let path = self.layout.split(split);
        let text = crate::io::read_text(&path).map_err(|e| DatasetError::io(&path, e))?;
        Ok(parse_id_list(&text))
    }

    pub fn joints(&self, id: &str) -> Result<Vec<[Vec3; JOINTS]>, DatasetError> {
        Ok(motion_npy::read_joints(&self.layout.joints(id))?)
    }

    /// Features of clip `id`, checked to have the width of `set`.
    pub fn features(&self, set: FeatureSet, id: &str) -> Result<Features, DatasetError> {
        let path = self.layout.features(set, id);
        let features = motion_npy::read_features(&path)?;
        if features.dim != set.dim() {
            let problem = format!(
                "{} features per frame, expected {}",
                features.dim,
                set.dim()
            );
            return Err(DatasetError::invalid(&path, problem));
        }
        Ok(features)
    }

    /// Joint rotations of clip `id` (`new_joint_rots/`, an extension).
    pub fn rotations(&self, id: &str) -> Result<Vec<[Quat; JOINTS]>, DatasetError> {
        Ok(motion_npy::read_rotations(&self.layout.rotations(id))?)
    }

    pub fn captions(&self, id: &str) -> Result<Vec<Caption>, DatasetError> {
        let path = self.layout.text(id);
        read_captions(&path)
    }

    /// `Mean`/`Std` of `set`, both of the set's width.
    pub fn stats(&self, set: FeatureSet) -> Result<FeatureStats, DatasetError> {
        let read = |path: &Path| -> Result<Vec<f32>, DatasetError> {
            let array = npy::read_array(path)?;
            if array.shape != [set.dim()] {
                let problem = format!("shape {:?}, expected ({},)", array.shape, set.dim());
                return Err(DatasetError::invalid(path, problem));
            }
            Ok(array.data)
        };
        Ok(FeatureStats {
            mean: read(&self.layout.mean(set))?,
            std: read(&self.layout.std(set))?,
        })
    }

    /// The train-time samples of `split` (see the module docs).
    pub fn training_set(
        &self,
        split: Split,
        set: FeatureSet,
        filter: &TrainFilter,
    ) -> Result<TrainingSet, DatasetError> {
        let mut out = TrainingSet::default();
        for id in self.split_ids(split)? {
            match self.clip_samples(&id, set, filter) {
                Ok(samples) if samples.is_empty() => out
                    .skipped
                    .push((id, "no sample passes the length filter".into())),
                Ok(samples) => out.samples.extend(samples),
                Err(e) => out.skipped.push((id, e.to_string())),
            }
        }
        out.samples.sort_by_key(|s| s.features.frames());
        Ok(out)
    }

    /// Samples of one clip: caption crops first, then the whole clip, as the reference adds them.
    fn clip_samples(
        &self,
        id: &str,
        set: FeatureSet,
        filter: &TrainFilter,
    ) -> Result<Vec<TrainSample>, DatasetError> {
        let features = self.features(set, id)?;
        let frames = features.frames();
        if !filter.accepts(frames) {
            return Ok(Vec::new());
        }
        let captions = self.captions(id)?;
        let mut samples = Vec::new();
        let mut whole = Vec::new();
        for (k, caption) in captions.into_iter().enumerate() {
            if caption.is_whole_clip() {
                whole.push(caption);
                continue;
            }
            let range = crop_range(frames, caption.start, caption.end, filter.fps);
            if !filter.accepts(range.len()) {
                continue;
            }
            let dim = features.dim;
            samples.push(TrainSample {
                name: format!("{id}#{k}"),
                clip_id: id.to_string(),
                start_frame: range.start,
                features: Features {
                    dim,
                    data: features.data[range.start * dim..range.end * dim].to_vec(),
                },
                captions: vec![caption],
            });
        }
        if !whole.is_empty() {
            samples.push(TrainSample {
                name: id.to_string(),
                clip_id: id.to_string(),
                start_frame: 0,
                features,
                captions: whole,
            });
        }
        Ok(samples)
    }
}

/// Reads and parses a caption file.
pub(crate) fn read_captions(path: &Path) -> Result<Vec<Caption>, DatasetError> {
    let text = crate::io::read_text(path).map_err(|e| DatasetError::io(path, e))?;
    parse_captions(&text).map_err(|(line, reason)| DatasetError::Caption {
        path: path.to_path_buf(),
        line,
        reason,
    })
}

pub(crate) fn parse_id_list(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect()
}

/// `motion[int(start·fps) : int(end·fps)]` with Python's truncation and slice clamping.
pub(crate) fn crop_range(frames: usize, start: f64, end: f64, fps: f64) -> std::ops::Range<usize> {
    let resolve = |t: f64| -> usize {
        let i = (t * fps).trunc();
        let n = frames as f64;
        let i = if i < 0.0 { (i + n).max(0.0) } else { i.min(n) };
        i as usize
    };
    let (a, b) = (resolve(start), resolve(end));
    a..b.max(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_follows_python_slicing() {
        assert_eq!(crop_range(100, 1.0, 3.0, 20.0), 20..60);
        assert_eq!(crop_range(100, 2.0, 9.0, 20.0), 40..100);
        assert_eq!(crop_range(100, 4.0, 3.0, 20.0), 80..80);
        assert_eq!(crop_range(100, 0.0, -1.0, 20.0), 0..80);
        assert_eq!(crop_range(100, 0.06, 1.0, 20.0), 1..20);
    }

    #[test]
    fn filter_bounds() {
        let f = TrainFilter::default();
        assert!(!f.accepts(39) && f.accepts(40) && f.accepts(199) && !f.accepts(200));
    }
}
