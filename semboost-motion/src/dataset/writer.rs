//! Writes a HumanML3D-layout dataset (used by the procedural generator, `semboost synth`).
//! Every file is written atomically.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};

use super::caption::{format_caption_line, Caption};
use super::error::DatasetError;
use super::layout::{DatasetLayout, FeatureSet, Split};
use super::stats::FeatureStats;
use crate::features::Features;
use crate::io::atomic::atomic_write;
use crate::io::motion_npy;
use crate::io::npy;
use crate::skeleton::JOINTS;

/// The files of one clip. `joints` go to `new_joints/` (HumanML3D stores the joints recovered
/// from the 263 features there, so they have the features' frame count), `features` to
/// `new_joint_vecs/`; rotations and 269 features are the optional extensions.
#[derive(Debug, Clone, Copy)]
pub struct ClipFiles<'a> {
    pub joints: &'a [[Vec3; JOINTS]],
    pub features: &'a Features,
    pub rotations: Option<&'a [[Quat; JOINTS]]>,
    pub features_269: Option<&'a Features>,
    pub captions: &'a [Caption],
}

/// Writer for one dataset root; creates the directories on [`DatasetWriter::create`].
#[derive(Debug, Clone)]
pub struct DatasetWriter {
    layout: DatasetLayout,
}

impl DatasetWriter {
    /// Creates `root` and its `new_joints/`, `new_joint_vecs/`, `texts/`, `new_joint_rots/`
    /// and `new_joint_vecs_269/` directories.
    pub fn create(root: impl Into<PathBuf>) -> Result<Self, DatasetError> {
        let layout = DatasetLayout::new(root);
        for dir in [
            layout.joints_dir(),
            layout.features_dir(FeatureSet::Hml263),
            layout.texts_dir(),
            layout.rotations_dir(),
            layout.features_dir(FeatureSet::Rot269),
        ] {
            std::fs::create_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
        }
        Ok(Self { layout })
    }

    pub fn layout(&self) -> &DatasetLayout {
        &self.layout
    }

    /// Writes every file of clip `id`.
    pub fn write_clip(&self, id: &str, clip: &ClipFiles<'_>) -> Result<(), DatasetError> {
        check_id(&self.layout.root, id)?;
        motion_npy::write_joints(&self.layout.joints(id), clip.joints)?;
        motion_npy::write_features(&self.layout.features(FeatureSet::Hml263, id), clip.features)?;
        if let Some(rotations) = clip.rotations {
            motion_npy::write_rotations(&self.layout.rotations(id), rotations)?;
        }
        if let Some(f269) = clip.features_269 {
            motion_npy::write_features(&self.layout.features(FeatureSet::Rot269, id), f269)?;
        }
        self.write_captions(id, clip.captions)
    }

    /// Writes `texts/ID.txt`, one caption line each.
    pub fn write_captions(&self, id: &str, captions: &[Caption]) -> Result<(), DatasetError> {
        check_id(&self.layout.root, id)?;
        let mut text = String::new();
        for c in captions {
            text.push_str(&format_caption_line(c));
            text.push('\n');
        }
        write_text(&self.layout.text(id), &text)
    }

    /// Writes `Mean.npy`/`Std.npy` (263) or `Mean_269.npy`/`Std_269.npy` (269).
    pub fn write_stats(&self, set: FeatureSet, stats: &FeatureStats) -> Result<(), DatasetError> {
        let dim = stats.mean.len();
        if stats.std.len() != dim {
            return Err(DatasetError::invalid(
                self.layout.std(set),
                "mean and std differ in length",
            ));
        }
        npy::write_f32(&self.layout.mean(set), &[dim], &stats.mean)?;
        npy::write_f32(&self.layout.std(set), &[dim], &stats.std)?;
        Ok(())
    }

    /// Writes a split file, one id per line.
    pub fn write_split<S: AsRef<str>>(&self, split: Split, ids: &[S]) -> Result<(), DatasetError> {
        let mut text = String::new();
        for id in ids {
            text.push_str(id.as_ref());
            text.push('\n');
        }
        write_text(&self.layout.split(split), &text)
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), DatasetError> {
    atomic_write(path, |w| w.write_all(text.as_bytes())).map_err(|e| DatasetError::io(path, e))
}

/// Clip ids become file names: refuse anything that could escape the directory.
fn check_id(root: &Path, id: &str) -> Result<(), DatasetError> {
    let bad = id.is_empty() || id.contains(['/', '\\', '\n', '\0']) || id == "." || id == "..";
    if bad {
        return Err(DatasetError::invalid(
            root,
            format!("invalid clip id {id:?}"),
        ));
    }
    Ok(())
}
