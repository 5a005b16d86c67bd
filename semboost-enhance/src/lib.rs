//! Semantic Enhancement (SemanticBoost, He et al. 2023, [§3.1](https://arxiv.org/abs/2310.20323)):
//! from a motion clip alone, describe what its caption leaves out — where the person travels,
//! where the head looks, where the arms are — and append it to the caption.
//!
//! Each part is an independent **extractor** (per-frame values from the joints, plus joint
//! rotations when the clip has them) and **translator** (per-frame status → words):
//! [`trajectory`], [`body_direction`], [`head`], [`arm`] (both hands and the left forearm). The
//! [`combiner`] down-samples, merges duplicates, drops flicker and finds repetitions; [`caption`]
//! puts the result into the authors' sentence:
//!
//! ```text
//! A person walks. During the process, the person moves to the south, the person looks forward
//! downward, then leftward backward, his left forearm moves to body's beside, then left front,
//! left back repeatly.
//! ```
//!
//! The per-frame classifiers ([`classify_trajectory`], [`classify_body_direction`],
//! [`classify_head`], [`classify_hand`], [`classify_left_forearm`]) are public, deterministic and
//! cheap: `semboost-eval` builds the TS / HOS / LFS status histograms from them
//! ([`status_histogram`]). Axes and compass words follow docs/design.md §Motion conventions.

pub mod arm;
pub mod body_direction;
pub mod caption;
pub mod combiner;
mod config;
pub mod dataset;
mod error;
pub mod frame;
pub mod head;
mod part;
pub mod status;
pub mod trajectory;
mod warning;

use glam::{Quat, Vec3};

pub use arm::{classify_hand, classify_left_forearm, ArmDirection, ArmPart, ArmStatus, Side};
pub use body_direction::{classify_body_direction, BodyDirection};
pub use config::{EnhanceConfig, DEFAULT_MIN_RUN_FRAMES, DEFAULT_STEP};
pub use error::EnhanceError;
pub use head::{
    classify_head, classify_head_with_rest, HeadPitch, HeadRestEstimate, HeadStatus, HeadYaw,
};
pub use part::Part;
pub use status::{status_histogram, Status};
pub use trajectory::{classify_trajectory, returns_to_start, Compass, TrajectoryStatus};
pub use warning::EnhanceWarning;

use combiner::Segment;
use semboost_motion::skeleton::JOINTS;

/// What the enhancement found for one part.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PartDescription {
    pub part: Part,
    /// One label per down-sampled step (after flicker removal).
    pub samples: Vec<&'static str>,
    /// The samples with consecutive duplicates merged.
    pub sequence: Vec<&'static str>,
    /// The clause this part adds to the caption.
    pub clause: String,
}

impl PartDescription {
    /// Number of words the clause adds.
    pub fn words(&self) -> usize {
        self.clause.split_whitespace().count()
    }
}

/// The description of one clip, to append to any of its captions.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Description {
    /// Frames of the clip.
    pub frames: usize,
    /// Described parts, in caption order (empty when the clip is too short).
    pub parts: Vec<PartDescription>,
    pub warnings: Vec<EnhanceWarning>,
}

impl Description {
    /// "During the process, …." — `None` when no part was described.
    pub fn sentence(&self) -> Option<String> {
        let clauses: Vec<&str> = self.parts.iter().map(|p| p.clause.as_str()).collect();
        caption::sentence(&clauses)
    }

    /// `caption` with the description appended; unchanged when there is none.
    pub fn apply(&self, caption: &str) -> String {
        match self.sentence() {
            Some(sentence) => caption::append_sentence(caption, &sentence),
            None => caption.to_string(),
        }
    }

    /// The description of `part`, if it was described.
    pub fn part(&self, part: Part) -> Option<&PartDescription> {
        self.parts.iter().find(|p| p.part == part)
    }
}

/// Describes a clip: `joints` (T, 22) and optional local `rotations` (T, 22) in the docs/design.md
/// joint-rotation convention.
///
/// A clip shorter than one down-sampled step (`config.step` frames) gives no parts and an
/// [`EnhanceWarning::ClipTooShort`]; bad input (empty, non-finite, mismatched rotations) is an
/// error.
pub fn describe(
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
    config: &EnhanceConfig,
) -> Result<Description, EnhanceError> {
    config.validate()?;
    frame::validate_joints(joints)?;
    if let Some(rotations) = rotations {
        frame::validate_rotations(joints, rotations)?;
    }
    let mut description = Description {
        frames: joints.len(),
        parts: Vec::new(),
        warnings: Vec::new(),
    };
    if joints.len() < config.step {
        description.warnings.push(EnhanceWarning::ClipTooShort {
            frames: joints.len(),
            step: config.step,
        });
        return Ok(description);
    }
    let mut parts = config.parts.clone();
    parts.sort();
    parts.dedup();
    for part in parts {
        let described = match part {
            Part::Trajectory => {
                let back = returns_to_start(joints);
                combine(classify_trajectory(joints)?, config, part, |s| {
                    caption::trajectory_clause(s, back)
                })
            }
            Part::BodyDirection => combine(
                classify_body_direction(joints)?,
                config,
                part,
                caption::body_direction_clause,
            ),
            Part::Head => {
                if rotations.is_none() {
                    description.warnings.push(EnhanceWarning::HeadFromPositions);
                }
                let statuses =
                    classify_head_with_rest(joints, rotations, config.head_rest_direction)?;
                combine(statuses, config, part, caption::head_clause)
            }
            Part::LeftHand => combine(classify_hand(joints, Side::Left)?, config, part, |s| {
                caption::arm_clause("his left hand", s)
            }),
            Part::RightHand => combine(classify_hand(joints, Side::Right)?, config, part, |s| {
                caption::arm_clause("his right hand", s)
            }),
            Part::LeftForearm => combine(classify_left_forearm(joints)?, config, part, |s| {
                caption::arm_clause("his left forearm", s)
            }),
        };
        description.parts.push(described);
    }
    Ok(description)
}

/// The enhanced caption of a clip and its description.
pub fn enhance_caption(
    caption: &str,
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
    config: &EnhanceConfig,
) -> Result<(String, Description), EnhanceError> {
    let description = describe(joints, rotations, config)?;
    Ok((description.apply(caption), description))
}

/// Flicker removal → down-sampling → merging → repetitions → clause.
fn combine<S: Status>(
    mut statuses: Vec<S>,
    config: &EnhanceConfig,
    part: Part,
    clause: impl Fn(&[Segment<S>]) -> String,
) -> PartDescription {
    combiner::remove_flicker(&mut statuses, config.min_run_frames);
    let samples = combiner::downsample(&statuses, config.step);
    let merged = combiner::merge_duplicates(&samples);
    let segments = combiner::segments(&merged);
    PartDescription {
        part,
        samples: samples.iter().map(|s| s.label()).collect(),
        sequence: merged.iter().map(|s| s.label()).collect(),
        clause: clause(&segments),
    }
}
