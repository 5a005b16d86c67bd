//! HumanML3D dataset directories (docs/design.md §Dataset layout): the file layout, caption lines,
//! split files, feature statistics, a writer (used by the procedural generator), a reader with
//! the reference's train-time filtering, and a validator behind `semboost dataset check`.
//!
//! Layout: `new_joints/ID.npy` (T,22,3), `new_joint_vecs/ID.npy` (T,263), `texts/ID.txt`,
//! `Mean.npy`, `Std.npy`, `train.txt`, `val.txt`, `test.txt`, `all.txt`; optional extensions
//! `new_joint_rots/ID.npy` (T,22,4) and `new_joint_vecs_269/ID.npy` (T,269) with
//! `Mean_269.npy`/`Std_269.npy`.

mod caption;
mod check;
mod error;
mod layout;
mod reader;
mod stats;
mod writer;

pub use caption::{format_caption_line, parse_caption_line, parse_captions, Caption};
pub use check::{check_dataset, check_dataset_with_progress, CheckReport, Problem, SplitCount};
pub use error::DatasetError;
pub use layout::{DatasetLayout, FeatureSet, Split};
pub use reader::{Dataset, TrainFilter, TrainSample, TrainingSet};
pub use stats::FeatureStats;
pub use writer::{ClipFiles, DatasetWriter};
