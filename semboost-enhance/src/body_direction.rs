//! Body direction: which world compass quarter the body faces (east / north / west / south),
//! from the hips-and-shoulders facing of [`super::frame::facing`] (paper §3.1).

use glam::Vec3;

use super::frame::{body_frames, validate_joints};
use super::{EnhanceError, Status};
use semboost_motion::skeleton::JOINTS;

/// Per-frame facing, in 90° sectors centred on the compass axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyDirection {
    North,
    West,
    South,
    East,
}

impl BodyDirection {
    const ALL: [BodyDirection; 4] = [Self::North, Self::West, Self::South, Self::East];

    /// The quarter a horizontal world vector points into (north = +Z, west = +X).
    pub fn of(forward: Vec3) -> Self {
        let angle = forward.x.atan2(forward.z);
        let sector = (angle / std::f32::consts::FRAC_PI_2).round() as i32;
        Self::ALL[sector.rem_euclid(4) as usize]
    }
}

impl Status for BodyDirection {
    const COUNT: usize = 4;

    fn index(self) -> usize {
        self as usize
    }

    fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    fn label(self) -> &'static str {
        match self {
            Self::North => "north",
            Self::West => "west",
            Self::South => "south",
            Self::East => "east",
        }
    }
}

/// Per-frame body directions of a clip (T frames → T statuses).
pub fn classify_body_direction(
    joints: &[[Vec3; JOINTS]],
) -> Result<Vec<BodyDirection>, EnhanceError> {
    validate_joints(joints)?;
    Ok(body_frames(joints)
        .iter()
        .map(|f| BodyDirection::of(f.forward))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::status::assert_status_contract;

    #[test]
    fn status_contract() {
        assert_status_contract::<BodyDirection>();
    }

    #[test]
    fn quarters() {
        assert_eq!(BodyDirection::of(Vec3::Z), BodyDirection::North);
        assert_eq!(BodyDirection::of(Vec3::NEG_X), BodyDirection::East);
        assert_eq!(
            BodyDirection::of(Vec3::new(0.9, 0.0, 0.3)),
            BodyDirection::West
        );
        assert_eq!(
            BodyDirection::of(Vec3::new(0.2, 0.0, -1.0)),
            BodyDirection::South
        );
    }
}
