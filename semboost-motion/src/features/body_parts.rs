//! Which feature columns belong to which joints, for body-part editing (MDM §5, "upper body
//! editing"): MDM's `data_loaders/humanml_utils.py` builds `HML_LOWER_BODY_MASK` by giving each
//! joint its columns in every block of the 263 layout — the root block (rotation velocity,
//! linear velocity, height) to the pelvis, the root-relative position and IK rotation of joints
//! 1..21, the local velocity of joints 0..21 — and the four foot contacts to the legs. We
//! derive the same mask from a joint set, so `lower-body` here is exactly MDM's mask, `upper-body`
//! its complement (`HML_UPPER_BODY_MASK = ~HML_LOWER_BODY_MASK`), and any joint list works too.
//!
//! The 269 layout differs only in its rotation block, which holds 22 rotations with the root's
//! first: the root's rotation goes with the pelvis.

use crate::features::{layout_263, layout_269, FeatureError, Representation};
use crate::skeleton::{joint, JOINTS, JOINT_NAMES};

/// MDM's `HML_LOWER_BODY_JOINTS`: pelvis, hips, knees, ankles, feet.
pub const LOWER_BODY_JOINTS: [usize; 9] = [
    joint::PELVIS,
    joint::LEFT_HIP,
    joint::RIGHT_HIP,
    joint::LEFT_KNEE,
    joint::RIGHT_KNEE,
    joint::LEFT_ANKLE,
    joint::RIGHT_ANKLE,
    joint::LEFT_FOOT,
    joint::RIGHT_FOOT,
];

/// The joint each foot-contact column describes (HumanML3D's `fid_l = [7, 10]`, `fid_r = [8,
/// 11]`, concatenated left then right), so a contact is kept exactly when its joint is.
pub const FOOT_CONTACT_JOINTS: [usize; 4] = [
    joint::LEFT_ANKLE,
    joint::LEFT_FOOT,
    joint::RIGHT_ANKLE,
    joint::RIGHT_FOOT,
];

/// Why a joint selection could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JointSelectionError {
    #[error("unknown joint {0:?}: use lower-body, upper-body or a comma list of HumanML3D joint names or indices 0..21 ({names})", names = JOINT_NAMES.join(", "))]
    UnknownJoint(String),
    #[error("the joint list is empty: use lower-body, upper-body or e.g. pelvis,left_hip")]
    Empty,
}

/// A set of joints, as 22 flags in HumanML3D order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointSet(pub [bool; JOINTS]);

impl JointSet {
    /// The joints listed.
    pub fn of(joints: &[usize]) -> Self {
        let mut flags = [false; JOINTS];
        for &j in joints.iter().filter(|j| **j < JOINTS) {
            flags[j] = true;
        }
        Self(flags)
    }

    /// MDM's lower body (with the root).
    pub fn lower_body() -> Self {
        Self::of(&LOWER_BODY_JOINTS)
    }

    /// Every joint not in the lower body (MDM's `SMPL_UPPER_BODY_JOINTS`).
    pub fn upper_body() -> Self {
        Self::lower_body().complement()
    }

    /// The joints not in `self`.
    pub fn complement(self) -> Self {
        Self(self.0.map(|f| !f))
    }

    /// `lower-body`, `upper-body`, or a comma-separated list of joint names (`left_wrist`,
    /// case-insensitive, `-` read as `_`) and indices.
    pub fn parse(text: &str) -> Result<Self, JointSelectionError> {
        match text.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "lower-body" | "lower" => return Ok(Self::lower_body()),
            "upper-body" | "upper" => return Ok(Self::upper_body()),
            _ => {}
        }
        let mut joints = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            joints.push(joint_index(item)?);
        }
        if joints.is_empty() {
            return Err(JointSelectionError::Empty);
        }
        Ok(Self::of(&joints))
    }

    /// Whether joint `j` is in the set.
    pub fn contains(&self, j: usize) -> bool {
        self.0.get(j).copied().unwrap_or(false)
    }

    /// The feature columns of these joints in a 263- or 269-wide layout (`true` = column
    /// belongs to a joint of the set).
    pub fn feature_columns(&self, width: usize) -> Result<Vec<bool>, FeatureError> {
        let repr = Representation::of_width(width)?;
        let mut cols = vec![false; width];
        let root = self.contains(joint::PELVIS);
        let root_block = layout_263::ROOT_ROT_VEL.start..layout_263::ROOT_Y.end;
        cols[root_block].iter_mut().for_each(|c| *c = root);
        for j in 1..JOINTS {
            mark(
                &mut cols,
                layout_263::RIC.start + 3 * (j - 1),
                3,
                self.contains(j),
            );
        }
        match repr {
            Representation::Hml263 => {
                for j in 1..JOINTS {
                    mark(
                        &mut cols,
                        layout_263::ROT6D.start + 6 * (j - 1),
                        6,
                        self.contains(j),
                    );
                }
            }
            Representation::Rot269 => {
                for j in 0..JOINTS {
                    mark(
                        &mut cols,
                        layout_269::ROT6D.start + 6 * j,
                        6,
                        self.contains(j),
                    );
                }
            }
        }
        let (vel, contact) = match repr {
            Representation::Hml263 => (layout_263::LOCAL_VEL.start, layout_263::FOOT_CONTACT.start),
            Representation::Rot269 => (layout_269::LOCAL_VEL.start, layout_269::FOOT_CONTACT.start),
        };
        for j in 0..JOINTS {
            mark(&mut cols, vel + 3 * j, 3, self.contains(j));
        }
        for (c, &j) in FOOT_CONTACT_JOINTS.iter().enumerate() {
            cols[contact + c] = self.contains(j);
        }
        Ok(cols)
    }
}

fn mark(cols: &mut [bool], start: usize, len: usize, value: bool) {
    cols[start..start + len].iter_mut().for_each(|c| *c = value);
}

fn joint_index(item: &str) -> Result<usize, JointSelectionError> {
    if let Ok(j) = item.parse::<usize>() {
        return (j < JOINTS)
            .then_some(j)
            .ok_or_else(|| JointSelectionError::UnknownJoint(item.to_string()));
    }
    let name = item.to_ascii_lowercase().replace('-', "_");
    JOINT_NAMES
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| JointSelectionError::UnknownJoint(item.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MDM's `HML_LOWER_BODY_MASK`, written out block by block as `humanml_utils.py` builds it.
    fn mdm_lower_body_mask() -> Vec<bool> {
        let binary: Vec<bool> = (0..JOINTS)
            .map(|j| LOWER_BODY_JOINTS.contains(&j))
            .collect();
        let repeat = |flags: &[bool], n: usize| -> Vec<bool> {
            flags
                .iter()
                .flat_map(|f| std::iter::repeat_n(*f, n))
                .collect()
        };
        let mut mask = vec![true; 4];
        mask.extend(repeat(&binary[1..], 3));
        mask.extend(repeat(&binary[1..], 6));
        mask.extend(repeat(&binary, 3));
        mask.extend([true; 4]);
        mask
    }

    #[test]
    fn lower_body_is_mdms_mask_and_upper_body_its_complement() {
        let lower = JointSet::lower_body().feature_columns(263).unwrap();
        assert_eq!(lower, mdm_lower_body_mask());
        let upper = JointSet::upper_body().feature_columns(263).unwrap();
        assert!(lower.iter().zip(&upper).all(|(l, u)| l != u));
    }

    #[test]
    fn root_rotation_of_269_goes_with_the_pelvis() {
        let cols = JointSet::of(&[joint::PELVIS]).feature_columns(269).unwrap();
        assert!(cols[0..4].iter().all(|c| *c));
        assert!(cols[layout_269::ROT6D.start..layout_269::ROT6D.start + 6]
            .iter()
            .all(|c| *c));
        assert_eq!(cols.iter().filter(|c| **c).count(), 4 + 6 + 3);
        let upper = JointSet::upper_body().feature_columns(269).unwrap();
        let lower = JointSet::lower_body().feature_columns(269).unwrap();
        assert!(lower.iter().zip(&upper).all(|(l, u)| l != u));
    }

    #[test]
    fn parses_names_indices_and_groups() {
        assert_eq!(
            JointSet::parse("Lower-Body").unwrap(),
            JointSet::lower_body()
        );
        assert_eq!(
            JointSet::parse("upper_body").unwrap(),
            JointSet::upper_body()
        );
        assert_eq!(
            JointSet::parse("left-wrist, 21").unwrap(),
            JointSet::of(&[joint::LEFT_WRIST, joint::RIGHT_WRIST])
        );
        assert!(matches!(
            JointSet::parse("left_tail"),
            Err(JointSelectionError::UnknownJoint(_))
        ));
        crate::assert_err!(JointSet::parse("22"), Err(JointSelectionError::UnknownJoint(m)) if m.contains("22"));
        assert_eq!(JointSet::parse(" , "), Err(JointSelectionError::Empty));
        crate::assert_err!(
            JointSet::lower_body().feature_columns(100),
            Err(crate::features::FeatureError::WrongWidth { .. })
        );
    }
}
