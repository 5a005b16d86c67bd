//! Training data: a [`BatchSource`](crate::train::BatchSource) over a HumanML3D-layout dataset
//! (real or the embedded procedural one), following the reference loader
//! (`Text2MotionDatasetV2` of T2M, used unchanged by MDM and SemanticBoost §4.1):
//!
//! - samples and the 40 ≤ frames < 200 filter come from [`semboost_motion::dataset`];
//! - each draw picks one of the sample's captions at random ([`CaptionChoice`] selects the
//!   original lines, the enhanced ones or all of them);
//! - the length is rounded down to a multiple of `unit_length` (4), one time in three one unit
//!   shorter ("double"), and a window of that length is cropped at a random offset ([`crop`]);
//! - features are normalised with the dataset's `Mean`/`Std` and zero-padded to
//!   `max_motion_length`, with a frame mask marking the valid rows.
//!
//! All randomness comes from the trainer's checkpointed stream, so a resumed run sees the same
//! batches.

mod captions;
mod config;
pub mod crop;
mod prepare;
mod source;

pub use captions::{is_enhanced_caption, select_captions, CaptionChoice};
pub use config::{DataConfig, SplitName, SynthMix, SynthSource};
pub use crop::{crop_window, CropPlan};
pub use prepare::{describe_frame, prepare_dataset, GENERATED_DATA_DIR};
pub use source::{CaptionConditioner, MotionData, MotionSample, MotionSource};
