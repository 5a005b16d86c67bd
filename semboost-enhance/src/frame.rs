//! The body frame every body-relative status is measured in (docs/design.md §Motion conventions):
//! forward `f` = the horizontal facing from hips and shoulders (HumanML3D's `across` rule),
//! up = +Y, right = `f × up`. Coordinates in this frame are `(x, y, z)` = (rightward, upward,
//! forward), so a person's left is −x.

use glam::{Quat, Vec3};

use super::EnhanceError;
use semboost_motion::skeleton::{joint, JOINTS};

/// A horizontal `across` vector shorter than this (metres) gives no usable facing: hips and
/// shoulders are then collapsed onto a vertical line, which no real pose does.
pub const MIN_ACROSS_LENGTH: f32 = 1e-4;

/// The horizontal body frame of one frame of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    /// Unit horizontal facing (y = 0).
    pub forward: Vec3,
    /// Unit horizontal right-hand side, `forward × up`.
    pub right: Vec3,
}

impl BodyFrame {
    /// The frame facing `forward` (projected to the horizontal plane and normalised); `None`
    /// when `forward` has no horizontal part.
    pub fn from_forward(forward: Vec3) -> Option<Self> {
        let horizontal = Vec3::new(forward.x, 0.0, forward.z);
        let forward = horizontal.try_normalize()?;
        Some(Self {
            forward,
            right: forward.cross(Vec3::Y),
        })
    }

    /// The canonical frame of HumanML3D: facing +Z, right = −X.
    pub const CANONICAL: Self = Self {
        forward: Vec3::Z,
        right: Vec3::NEG_X,
    };

    /// `v` (a world-frame vector) in body coordinates (rightward, upward, forward).
    pub fn to_body(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.right), v.y, v.dot(self.forward))
    }
}

/// The facing of one frame from hips and shoulders, `None` if degenerate.
///
/// `across = (r_hip − l_hip) + (r_shoulder − l_shoulder)`, `forward = up × across`, as in
/// HumanML3D's `process_file`.
pub fn facing(pose: &[Vec3; JOINTS]) -> Option<Vec3> {
    let across = (pose[joint::RIGHT_HIP] - pose[joint::LEFT_HIP])
        + (pose[joint::RIGHT_SHOULDER] - pose[joint::LEFT_SHOULDER]);
    let across = Vec3::new(across.x, 0.0, across.z);
    if across.length() < MIN_ACROSS_LENGTH {
        return None;
    }
    Some(Vec3::Y.cross(across).normalize())
}

/// The body frame of every frame. A degenerate frame (see [`MIN_ACROSS_LENGTH`]) inherits the
/// previous frame's body frame, or the canonical +Z facing at the start, so the result is always
/// defined and deterministic.
pub fn body_frames(joints: &[[Vec3; JOINTS]]) -> Vec<BodyFrame> {
    let mut previous = None;
    let mut frames = Vec::with_capacity(joints.len());
    for pose in joints {
        let frame = facing(pose)
            .and_then(BodyFrame::from_forward)
            .or(previous)
            .unwrap_or(BodyFrame::CANONICAL);
        previous = Some(frame);
        frames.push(frame);
    }
    // A degenerate start takes the first usable facing rather than an arbitrary +Z.
    if let Some(first_good) = joints.iter().position(|p| facing(p).is_some()) {
        let frame = frames[first_good];
        frames[..first_good].iter_mut().for_each(|f| *f = frame);
    }
    frames
}

/// Checks that a clip is non-empty and finite.
pub fn validate_joints(joints: &[[Vec3; JOINTS]]) -> Result<(), EnhanceError> {
    if joints.is_empty() {
        return Err(EnhanceError::Empty);
    }
    for (frame, pose) in joints.iter().enumerate() {
        if let Some(joint) = pose.iter().position(|p| !p.is_finite()) {
            return Err(EnhanceError::NonFiniteJoint { frame, joint });
        }
    }
    Ok(())
}

/// Checks that rotations match the joints frame for frame and are finite, non-zero quaternions.
pub fn validate_rotations(
    joints: &[[Vec3; JOINTS]],
    rotations: &[[Quat; JOINTS]],
) -> Result<(), EnhanceError> {
    if rotations.len() != joints.len() {
        return Err(EnhanceError::RotationFrameMismatch {
            joints: joints.len(),
            rotations: rotations.len(),
        });
    }
    for (frame, rots) in rotations.iter().enumerate() {
        if let Some(joint) = rots
            .iter()
            .position(|q| !q.is_finite() || q.length_squared() < 1e-12)
        {
            return Err(EnhanceError::BadRotation { frame, joint });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_facing(forward: Vec3) -> [Vec3; JOINTS] {
        let frame = BodyFrame::from_forward(forward).unwrap();
        let mut pose = [Vec3::ZERO; JOINTS];
        pose[joint::LEFT_HIP] = -0.1 * frame.right;
        pose[joint::RIGHT_HIP] = 0.1 * frame.right;
        pose[joint::LEFT_SHOULDER] = -0.2 * frame.right + Vec3::Y;
        pose[joint::RIGHT_SHOULDER] = 0.2 * frame.right + Vec3::Y;
        pose
    }

    #[test]
    fn canonical_pose_faces_plus_z_with_left_plus_x() {
        let mut pose = [Vec3::ZERO; JOINTS];
        pose[joint::LEFT_HIP] = Vec3::X * 0.1;
        pose[joint::RIGHT_HIP] = Vec3::X * -0.1;
        pose[joint::LEFT_SHOULDER] = Vec3::new(0.2, 0.5, 0.0);
        pose[joint::RIGHT_SHOULDER] = Vec3::new(-0.2, 0.5, 0.0);
        let f = facing(&pose).unwrap();
        assert!((f - Vec3::Z).length() < 1e-6);
        let frame = BodyFrame::from_forward(f).unwrap();
        assert!((frame.right - Vec3::NEG_X).length() < 1e-6);
        // The person's left (+X) is negative x in body coordinates.
        assert!(frame.to_body(Vec3::X).x < 0.0);
    }

    #[test]
    fn degenerate_frames_inherit_a_neighbour() {
        let east = pose_facing(Vec3::NEG_X);
        let clip = vec![[Vec3::ZERO; JOINTS], east, [Vec3::ZERO; JOINTS]];
        let frames = body_frames(&clip);
        for frame in frames {
            assert!((frame.forward - Vec3::NEG_X).length() < 1e-6);
        }
    }

    #[test]
    fn validation_names_the_bad_frame() {
        let mut clip = vec![[Vec3::ZERO; JOINTS]; 3];
        clip[2][5].y = f32::NAN;
        assert_eq!(
            validate_joints(&clip),
            Err(EnhanceError::NonFiniteJoint { frame: 2, joint: 5 })
        );
        assert_eq!(validate_joints(&[]), Err(EnhanceError::Empty));
        let rots = vec![[Quat::IDENTITY; JOINTS]; 2];
        assert!(matches!(
            validate_rotations(&clip, &rots),
            Err(EnhanceError::RotationFrameMismatch { .. })
        ));
    }
}
