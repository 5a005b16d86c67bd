//! Where each file of a HumanML3D-layout directory lives.

use std::path::{Path, PathBuf};

/// A dataset split file (`train.txt`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Split {
    Train,
    Val,
    Test,
    All,
}

impl Split {
    pub const ALL: [Split; 4] = [Split::Train, Split::Val, Split::Test, Split::All];

    pub fn file_name(self) -> &'static str {
        match self {
            Split::Train => "train.txt",
            Split::Val => "val.txt",
            Split::Test => "test.txt",
            Split::All => "all.txt",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            "all" => Ok(Split::All),
            other => Err(format!("unknown split {other:?} (train, val, test, all)")),
        }
    }
}

/// Which feature directory a reader uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FeatureSet {
    /// `new_joint_vecs/` (263 features), statistics `Mean.npy`/`Std.npy`.
    Hml263,
    /// `new_joint_vecs_269/` (269 features), statistics `Mean_269.npy`/`Std_269.npy`.
    Rot269,
}

impl FeatureSet {
    pub fn dir_name(self) -> &'static str {
        match self {
            FeatureSet::Hml263 => "new_joint_vecs",
            FeatureSet::Rot269 => "new_joint_vecs_269",
        }
    }

    pub fn dim(self) -> usize {
        match self {
            FeatureSet::Hml263 => crate::features::FEATURE_DIM_263,
            FeatureSet::Rot269 => crate::features::FEATURE_DIM_269,
        }
    }

    fn stats_suffix(self) -> &'static str {
        match self {
            FeatureSet::Hml263 => "",
            FeatureSet::Rot269 => "_269",
        }
    }
}

/// Paths inside one dataset root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DatasetLayout {
    pub root: PathBuf,
}

impl DatasetLayout {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn joints_dir(&self) -> PathBuf {
        self.root.join("new_joints")
    }
    pub fn features_dir(&self, set: FeatureSet) -> PathBuf {
        self.root.join(set.dir_name())
    }
    pub fn rotations_dir(&self) -> PathBuf {
        self.root.join("new_joint_rots")
    }
    pub fn texts_dir(&self) -> PathBuf {
        self.root.join("texts")
    }

    pub fn joints(&self, id: &str) -> PathBuf {
        npy_in(&self.joints_dir(), id)
    }
    pub fn features(&self, set: FeatureSet, id: &str) -> PathBuf {
        npy_in(&self.features_dir(set), id)
    }
    pub fn rotations(&self, id: &str) -> PathBuf {
        npy_in(&self.rotations_dir(), id)
    }
    pub fn text(&self, id: &str) -> PathBuf {
        self.texts_dir().join(format!("{id}.txt"))
    }
    pub fn mean(&self, set: FeatureSet) -> PathBuf {
        self.root.join(format!("Mean{}.npy", set.stats_suffix()))
    }
    pub fn std(&self, set: FeatureSet) -> PathBuf {
        self.root.join(format!("Std{}.npy", set.stats_suffix()))
    }
    pub fn split(&self, split: Split) -> PathBuf {
        self.root.join(split.file_name())
    }
}

fn npy_in(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.npy"))
}
