//! Head orientation relative to the body (paper §3.1, equation 1): a target vector from the head
//! is expressed in the reference frame of the torso (the hips-and-shoulders body frame of
//! [`super::frame`]), and its yaw and pitch there are translated into words.
//!
//! **With rotations** (the `--rotations` convention of docs/design.md: joint 15's world rotation
//! orients the face) the target vector is the face direction `G[15] · +Z` (+Z is where the face
//! looks in the rest pose at canonical facing). This sees every head turn and nod.
//!
//! **With positions only** the target vector is the neck→head bone. A joint's own rotation never
//! moves a position, so the head joint's rotation is invisible and only what the *neck* does
//! shows: the bone's swing away from its rest direction ([`EnhanceConfig::head_rest_direction`],
//! in body coordinates) is applied to the rest face direction. On the T2M rest skeleton
//! ([`semboost_motion::skeleton::TARGET_OFFSETS`], also used by our forward kinematics and synthetic data)
//! the head bone points forward at rest, so neck yaw and pitch are both seen in full. On skeletons
//! whose head bone points mostly up (SMPL-derived HumanML3D joints) set the rest direction to
//! that skeleton's neutral bone: pitch is then still seen, but yaw only through the bone's small
//! forward part, so positions-only yaw is weak there and twisting the head about the bone is
//! never seen. There is no face, nose or ear joint in the 22-joint skeleton to do better.
//!
//! [`EnhanceConfig::head_rest_direction`]: super::EnhanceConfig::head_rest_direction

use glam::{Quat, Vec3};

use super::frame::{body_frames, validate_joints, validate_rotations, BodyFrame};
use super::{EnhanceError, Status};
use semboost_motion::skeleton::{joint, JOINTS, KINEMATIC_CHAIN};

/// Yaw (degrees) from which the head counts as turned: gaze shifts under ~35° are mostly made
/// with the eyes and occur constantly while walking; a deliberate 60° turn sits well above.
pub const HEAD_TURN_MIN_DEG: f32 = 35.0;

/// Yaw (degrees) beyond which the face points behind the line of the shoulders (turned and
/// backward): the neck alone turns ~80°, so this needs the torso's help as well.
pub const HEAD_BACKWARD_MIN_DEG: f32 = 125.0;

/// Yaw (degrees) within which of straight behind the face reads plain "backward".
pub const HEAD_FULL_BACK_MIN_DEG: f32 = 160.0;

/// Pitch (degrees) from which the head counts as tilted up or down: posture alone varies the
/// head's pitch by about ±15–20°.
pub const HEAD_PITCH_MIN_DEG: f32 = 25.0;

/// The neck→head direction at rest on the T2M skeleton (`TARGET_OFFSETS[15]` is +Z).
pub const T2M_REST_HEAD_DIRECTION: Vec3 = Vec3::Z;

/// The horizontal part of a head turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadYaw {
    Forward,
    Leftward,
    LeftwardBackward,
    Backward,
    RightwardBackward,
    Rightward,
}

/// The vertical part of a head turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadPitch {
    Level,
    Upward,
    Downward,
}

/// Per-frame head orientation relative to the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct HeadStatus {
    pub yaw: HeadYaw,
    pub pitch: HeadPitch,
}

const YAWS: [HeadYaw; 6] = [
    HeadYaw::Forward,
    HeadYaw::Leftward,
    HeadYaw::LeftwardBackward,
    HeadYaw::Backward,
    HeadYaw::RightwardBackward,
    HeadYaw::Rightward,
];
const PITCHES: [HeadPitch; 3] = [HeadPitch::Level, HeadPitch::Upward, HeadPitch::Downward];

/// Labels in index order (`yaw * 3 + pitch`).
const HEAD_LABELS: [&str; 18] = [
    "forward",
    "forward upward",
    "forward downward",
    "leftward",
    "leftward upward",
    "leftward downward",
    "leftward backward",
    "leftward backward upward",
    "leftward backward downward",
    "backward",
    "backward upward",
    "backward downward",
    "rightward backward",
    "rightward backward upward",
    "rightward backward downward",
    "rightward",
    "rightward upward",
    "rightward downward",
];

impl Status for HeadStatus {
    const COUNT: usize = 18;

    fn index(self) -> usize {
        self.yaw as usize * PITCHES.len() + self.pitch as usize
    }

    fn from_index(index: usize) -> Option<Self> {
        (index < Self::COUNT).then(|| Self {
            yaw: YAWS[index / PITCHES.len()],
            pitch: PITCHES[index % PITCHES.len()],
        })
    }

    fn label(self) -> &'static str {
        HEAD_LABELS[self.index()]
    }
}

impl HeadStatus {
    /// The status of a face direction given in body coordinates (rightward, upward, forward).
    pub fn of_body_direction(face: Vec3) -> Self {
        let face = face.normalize_or(Vec3::Z);
        // Left is −x in body coordinates; positive yaw = turned to the person's left.
        let yaw = (-face.x).atan2(face.z).to_degrees();
        let pitch = face.y.clamp(-1.0, 1.0).asin().to_degrees();
        let side_is_left = yaw > 0.0;
        let yaw = match yaw.abs() {
            a if a < HEAD_TURN_MIN_DEG => HeadYaw::Forward,
            a if a < HEAD_BACKWARD_MIN_DEG => {
                if side_is_left {
                    HeadYaw::Leftward
                } else {
                    HeadYaw::Rightward
                }
            }
            a if a < HEAD_FULL_BACK_MIN_DEG => {
                if side_is_left {
                    HeadYaw::LeftwardBackward
                } else {
                    HeadYaw::RightwardBackward
                }
            }
            _ => HeadYaw::Backward,
        };
        let pitch = if pitch >= HEAD_PITCH_MIN_DEG {
            HeadPitch::Upward
        } else if pitch <= -HEAD_PITCH_MIN_DEG {
            HeadPitch::Downward
        } else {
            HeadPitch::Level
        };
        Self { yaw, pitch }
    }
}

/// The world rotation of the head (joint 15) from local rotations, composing only the spine
/// chain (pelvis → spine1 → spine2 → spine3 → neck → head).
pub fn head_world_rotation(local: &[Quat; JOINTS]) -> Quat {
    let spine = KINEMATIC_CHAIN[2];
    debug_assert_eq!(spine.last(), Some(&joint::HEAD));
    spine
        .iter()
        .fold(Quat::IDENTITY, |g, &j| g * local[j].normalize())
}

/// Face directions in body coordinates, one per frame.
///
/// `rotations`: local rotations in the docs/design.md convention (root in world frame), or `None`
/// for the positions-only estimate (see the module docs); `rest_head_direction` is used only
/// then.
pub fn face_directions(
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
    rest_head_direction: Vec3,
) -> Vec<Vec3> {
    let frames = body_frames(joints);
    match rotations {
        Some(rotations) => frames
            .iter()
            .zip(rotations)
            .map(|(frame, local)| frame.to_body(head_world_rotation(local) * Vec3::Z))
            .collect(),
        None => {
            let rest = rest_head_direction.normalize_or(T2M_REST_HEAD_DIRECTION);
            frames
                .iter()
                .zip(joints)
                .map(|(frame, pose)| face_from_positions(frame, pose, rest))
                .collect()
        }
    }
}

/// Positions-only face direction: the rest face (+Z) swung like the neck→head bone is swung
/// away from `rest`.
fn face_from_positions(frame: &BodyFrame, pose: &[Vec3; JOINTS], rest: Vec3) -> Vec3 {
    let bone = frame.to_body(pose[joint::HEAD] - pose[joint::NECK]);
    match bone.try_normalize() {
        Some(bone) => Quat::from_rotation_arc(rest, bone) * Vec3::Z,
        None => Vec3::Z,
    }
}

/// The neck→head bone in body coordinates (unit), one per frame (`None` for a zero-length bone).
pub fn head_bone_directions(joints: &[[Vec3; JOINTS]]) -> Vec<Option<Vec3>> {
    body_frames(joints)
        .iter()
        .zip(joints)
        .map(|(frame, pose)| {
            frame
                .to_body(pose[joint::HEAD] - pose[joint::NECK])
                .try_normalize()
        })
        .collect()
}

/// Running mean of neck→head directions (body coordinates) over many clips: an estimate of a
/// skeleton's neutral head bone for the positions-only path, on the assumption that people look
/// ahead on average. Feed it clips with [`HeadRestEstimate::add_clip`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadRestEstimate {
    sum: Vec3,
    frames: usize,
}

impl HeadRestEstimate {
    /// Adds every frame of a clip (non-finite frames are ignored).
    pub fn add_clip(&mut self, joints: &[[Vec3; JOINTS]]) {
        for d in head_bone_directions(joints).into_iter().flatten() {
            if d.is_finite() {
                self.sum += d;
                self.frames += 1;
            }
        }
    }

    /// Frames seen so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The mean direction, `None` before any frame or if the directions cancel out.
    pub fn direction(&self) -> Option<Vec3> {
        (self.frames > 0)
            .then_some(self.sum)
            .and_then(Vec3::try_normalize)
    }
}

/// Per-frame head statuses with the T2M rest skeleton for the positions-only path.
pub fn classify_head(
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
) -> Result<Vec<HeadStatus>, EnhanceError> {
    classify_head_with_rest(joints, rotations, T2M_REST_HEAD_DIRECTION)
}

/// Per-frame head statuses (T frames → T statuses), with the neutral neck→head direction (body
/// coordinates) the positions-only path measures against.
pub fn classify_head_with_rest(
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
    rest_head_direction: Vec3,
) -> Result<Vec<HeadStatus>, EnhanceError> {
    validate_joints(joints)?;
    if let Some(rotations) = rotations {
        validate_rotations(joints, rotations)?;
    }
    if !rest_head_direction.is_finite() || rest_head_direction.length_squared() < 1e-12 {
        return Err(EnhanceError::Config(format!(
            "head rest direction {rest_head_direction} is not a non-zero finite vector"
        )));
    }
    Ok(face_directions(joints, rotations, rest_head_direction)
        .into_iter()
        .map(HeadStatus::of_body_direction)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::status::assert_status_contract;

    #[test]
    fn status_contract() {
        assert_status_contract::<HeadStatus>();
    }

    fn yawed(deg: f32) -> Vec3 {
        // Body coordinates: left is −x.
        let r = deg.to_radians();
        Vec3::new(-r.sin(), 0.0, r.cos())
    }

    #[test]
    fn yaw_sectors() {
        let yaw = |d| HeadStatus::of_body_direction(yawed(d)).yaw;
        assert_eq!(yaw(0.0), HeadYaw::Forward);
        assert_eq!(yaw(60.0), HeadYaw::Leftward);
        assert_eq!(yaw(-60.0), HeadYaw::Rightward);
        assert_eq!(yaw(140.0), HeadYaw::LeftwardBackward);
        assert_eq!(yaw(-140.0), HeadYaw::RightwardBackward);
        assert_eq!(yaw(179.0), HeadYaw::Backward);
    }

    #[test]
    fn rest_estimate_averages_bone_directions() {
        let mut pose = [Vec3::ZERO; JOINTS];
        pose[joint::LEFT_HIP] = Vec3::X * 0.1;
        pose[joint::RIGHT_HIP] = Vec3::X * -0.1;
        pose[joint::NECK] = Vec3::Y;
        pose[joint::HEAD] = Vec3::new(0.0, 1.1, 0.0);
        let mut tilted = pose;
        tilted[joint::HEAD] = Vec3::new(0.0, 1.0, 0.1);
        let mut estimate = HeadRestEstimate::default();
        assert_eq!(estimate.direction(), None);
        estimate.add_clip(&[pose, tilted]);
        let d = estimate.direction().unwrap();
        assert_eq!(estimate.frames(), 2);
        // Up and forward (body z) averaged: 45° between them.
        assert!(
            (d - Vec3::new(0.0, 1.0, 1.0).normalize()).length() < 1e-5,
            "{d}"
        );
    }

    #[test]
    fn pitch_and_labels() {
        let down = HeadStatus::of_body_direction(Vec3::new(0.0, -0.7, 0.7));
        assert_eq!(down.label(), "forward downward");
        let up_left = HeadStatus::of_body_direction(Vec3::new(-0.7, 0.7, 0.1));
        assert_eq!(up_left.label(), "leftward upward");
    }
}
