//! Hands and the left forearm relative to the hips (paper §3.1): where a point of the arm sits
//! around the pelvis in the body frame — one of eight horizontal directions, "body's beside"
//! when it hangs by the body, and "up" / "raise up" when it is above the shoulder.
//!
//! The point is the wrist for a hand and the midpoint of the left elbow and wrist for the left
//! forearm. Horizontal offsets are measured from the pelvis joint in the body frame of
//! [`super::frame`]; height is measured against the same side's shoulder joint.

use glam::Vec3;

use super::frame::{body_frames, validate_joints, BodyFrame};
use super::{EnhanceError, Status};
use semboost_motion::skeleton::{joint, JOINTS};

/// Forward/backward offset (m) from the pelvis that counts as front/back: a hanging arm sways
/// less than ~0.08 m while standing or strolling, a swing or a reach goes well past 0.15 m.
pub const ARM_SAGITTAL_MIN: f32 = 0.12;

/// Sideways offset (m) from the pelvis that makes a front/back position a *left/right* front/back:
/// about the hip joint's distance from the pelvis (0.10 m on the T2M skeleton), so a point in
/// line with or outside that hip is on that side.
pub const ARM_LATERAL_MIN: f32 = 0.10;

/// Sideways offset (m) up to which a point that is neither in front nor behind still hangs by the
/// body: a hanging forearm sits 0.14–0.25 m from the pelvis axis, an arm held out sideways
/// puts it beyond 0.3 m.
pub const ARM_BESIDE_LATERAL_MAX: f32 = 0.30;

/// Height (m) above the same side's shoulder joint from which the point is "up": above joint
/// jitter and the few centimetres a shrug lifts it.
pub const ARM_UP_MARGIN: f32 = 0.05;

/// Which arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

/// A horizontal direction around the hips, in the body frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmDirection {
    Front,
    LeftFront,
    Left,
    LeftBack,
    Back,
    RightBack,
    Right,
    RightFront,
}

impl ArmDirection {
    pub const ALL: [ArmDirection; 8] = [
        Self::Front,
        Self::LeftFront,
        Self::Left,
        Self::LeftBack,
        Self::Back,
        Self::RightBack,
        Self::Right,
        Self::RightFront,
    ];
}

/// Per-frame position of a hand or forearm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmStatus {
    /// Hanging by the body, at or below the shoulder.
    Beside,
    /// Above the shoulder and not away from the body horizontally: raised straight up.
    RaiseUp,
    /// Away from the body in a horizontal direction, `up` when above the shoulder.
    Toward { direction: ArmDirection, up: bool },
}

const ARM_LABELS: [&str; 18] = [
    "body's beside",
    "raise up",
    "front",
    "left front",
    "left",
    "left back",
    "back",
    "right back",
    "right",
    "right front",
    "front up",
    "left front up",
    "left up",
    "left back up",
    "back up",
    "right back up",
    "right up",
    "right front up",
];

impl Status for ArmStatus {
    const COUNT: usize = 18;

    fn index(self) -> usize {
        match self {
            Self::Beside => 0,
            Self::RaiseUp => 1,
            Self::Toward { direction, up } => 2 + 8 * usize::from(up) + direction as usize,
        }
    }

    fn from_index(index: usize) -> Option<Self> {
        match index {
            0 => Some(Self::Beside),
            1 => Some(Self::RaiseUp),
            i if i < Self::COUNT => Some(Self::Toward {
                direction: ArmDirection::ALL[(i - 2) % 8],
                up: i >= 10,
            }),
            _ => None,
        }
    }

    fn label(self) -> &'static str {
        ARM_LABELS[self.index()]
    }
}

impl ArmStatus {
    /// The status of a point at `offset` from the pelvis in body coordinates (rightward,
    /// upward, forward), `height_over_shoulder` metres above the same side's shoulder.
    pub fn of_offset(offset: Vec3, height_over_shoulder: f32) -> Self {
        let up = height_over_shoulder > ARM_UP_MARGIN;
        let left = -offset.x;
        let forward = offset.z;
        let lateral = if left > ARM_LATERAL_MIN {
            1
        } else if left < -ARM_LATERAL_MIN {
            -1
        } else {
            0
        };
        let direction = if forward > ARM_SAGITTAL_MIN {
            match lateral {
                1 => ArmDirection::LeftFront,
                -1 => ArmDirection::RightFront,
                _ => ArmDirection::Front,
            }
        } else if forward < -ARM_SAGITTAL_MIN {
            match lateral {
                1 => ArmDirection::LeftBack,
                -1 => ArmDirection::RightBack,
                _ => ArmDirection::Back,
            }
        } else if left.abs() <= ARM_BESIDE_LATERAL_MAX {
            return if up { Self::RaiseUp } else { Self::Beside };
        } else if left > 0.0 {
            ArmDirection::Left
        } else {
            ArmDirection::Right
        };
        Self::Toward { direction, up }
    }
}

/// The tracked point of an arm part in one pose.
fn part_point(pose: &[Vec3; JOINTS], part: ArmPart) -> Vec3 {
    match part {
        ArmPart::Hand(Side::Left) => pose[joint::LEFT_WRIST],
        ArmPart::Hand(Side::Right) => pose[joint::RIGHT_WRIST],
        ArmPart::LeftForearm => 0.5 * (pose[joint::LEFT_ELBOW] + pose[joint::LEFT_WRIST]),
    }
}

/// The arm parts the enhancement tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmPart {
    Hand(Side),
    LeftForearm,
}

impl ArmPart {
    fn shoulder(self) -> usize {
        match self {
            Self::Hand(Side::Right) => joint::RIGHT_SHOULDER,
            _ => joint::LEFT_SHOULDER,
        }
    }
}

fn arm_status(frame: &BodyFrame, pose: &[Vec3; JOINTS], part: ArmPart) -> ArmStatus {
    let point = part_point(pose, part);
    let offset = frame.to_body(point - pose[joint::PELVIS]);
    ArmStatus::of_offset(offset, point.y - pose[part.shoulder()].y)
}

/// Per-frame statuses of one arm part (T frames → T statuses).
pub fn classify_arm(
    joints: &[[Vec3; JOINTS]],
    part: ArmPart,
) -> Result<Vec<ArmStatus>, EnhanceError> {
    validate_joints(joints)?;
    Ok(body_frames(joints)
        .iter()
        .zip(joints)
        .map(|(frame, pose)| arm_status(frame, pose, part))
        .collect())
}

/// Per-frame statuses of a hand (the wrist) relative to the hips.
pub fn classify_hand(
    joints: &[[Vec3; JOINTS]],
    side: Side,
) -> Result<Vec<ArmStatus>, EnhanceError> {
    classify_arm(joints, ArmPart::Hand(side))
}

/// Per-frame statuses of the left forearm (midpoint of left elbow and wrist) relative to the hips.
pub fn classify_left_forearm(joints: &[[Vec3; JOINTS]]) -> Result<Vec<ArmStatus>, EnhanceError> {
    classify_arm(joints, ArmPart::LeftForearm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::status::assert_status_contract;

    #[test]
    fn status_contract() {
        assert_status_contract::<ArmStatus>();
    }

    // Body coordinates: x = rightward, so the person's left is −x.
    fn at(left: f32, forward: f32) -> Vec3 {
        Vec3::new(-left, 0.0, forward)
    }

    #[test]
    fn hanging_is_beside_and_swings_are_left_front_back() {
        assert_eq!(
            ArmStatus::of_offset(at(0.15, 0.02), -0.4),
            ArmStatus::Beside
        );
        assert_eq!(
            ArmStatus::of_offset(at(0.15, 0.2), -0.4).label(),
            "left front"
        );
        assert_eq!(
            ArmStatus::of_offset(at(0.15, -0.2), -0.4).label(),
            "left back"
        );
        assert_eq!(
            ArmStatus::of_offset(at(-0.15, 0.3), -0.4).label(),
            "right front"
        );
        assert_eq!(ArmStatus::of_offset(at(0.05, 0.3), -0.4).label(), "front");
        assert_eq!(ArmStatus::of_offset(at(0.5, 0.0), 0.0).label(), "left");
    }

    #[test]
    fn above_the_shoulder_is_up() {
        assert_eq!(ArmStatus::of_offset(at(0.15, 0.0), 0.3), ArmStatus::RaiseUp);
        assert_eq!(
            ArmStatus::of_offset(at(0.15, 0.3), 0.3).label(),
            "left front up"
        );
    }
}
