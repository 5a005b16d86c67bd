//! Trajectory: the root's direction of travel in world compass words (paper §3.1; docs/design.md
//! §Motion conventions: north = +Z, south = −Z, west = +X, east = −X).
//!
//! Extractor: the root's horizontal velocity, a central difference over
//! ±[`TRAJECTORY_HALF_WINDOW`] frames. Translator: [`STILL_SPEED`] separates "stays in place"
//! from the eight compass sectors of 45° each. The combiner adds "finally back to the middle"
//! when [`returns_to_start`] holds.

use glam::Vec3;

use super::frame::validate_joints;
use super::{EnhanceError, Status};
use semboost_motion::skeleton::{FPS, JOINTS};

/// Half width (frames) of the velocity window: ±5 frames = 0.5 s spans one step, so the pelvis'
/// side-to-side sway of a gait cycle cancels out while a turn still shows within half a second.
pub const TRAJECTORY_HALF_WINDOW: usize = 5;

/// Root speed (m/s) below which the person stays in place: standing sway and shuffling stay
/// under ~0.1 m/s, the slowest walks in HumanML3D are ~0.5 m/s.
pub const STILL_SPEED: f32 = 0.2;

/// The clip returns to its start when it ends within this distance (m) of it: about one
/// foot length, the precision with which people come back to a mark.
pub const RETURN_RADIUS: f32 = 0.35;

/// ...and only when it went at least this far (m) away first: three times [`RETURN_RADIUS`], so
/// swaying on the spot never reads as a journey there and back.
pub const RETURN_MIN_EXCURSION: f32 = 1.05;

/// A world compass direction in 45° sectors (north = +Z, west = +X).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Compass {
    North,
    NorthWest,
    West,
    SouthWest,
    South,
    SouthEast,
    East,
    NorthEast,
}

impl Compass {
    /// All eight, counter-clockwise seen from above (+Y), starting at north.
    pub const ALL: [Compass; 8] = [
        Self::North,
        Self::NorthWest,
        Self::West,
        Self::SouthWest,
        Self::South,
        Self::SouthEast,
        Self::East,
        Self::NorthEast,
    ];

    /// The sector of a horizontal world vector (its y is ignored); `None` for a zero vector.
    pub fn of(v: Vec3) -> Option<Self> {
        if v.x == 0.0 && v.z == 0.0 {
            return None;
        }
        // Angle from north (+Z) toward west (+X): counter-clockwise seen from above.
        let angle = v.x.atan2(v.z);
        let sector = (angle / std::f32::consts::FRAC_PI_4).round() as i32;
        Some(Self::ALL[sector.rem_euclid(8) as usize])
    }

    /// The unit world vector at the centre of the sector.
    pub fn direction(self) -> Vec3 {
        let k = self as usize as f32;
        let angle = k * std::f32::consts::FRAC_PI_4;
        Vec3::new(angle.sin(), 0.0, angle.cos())
    }

    /// "north", "north west", …
    pub fn word(self) -> &'static str {
        match self {
            Self::North => "north",
            Self::NorthWest => "north west",
            Self::West => "west",
            Self::SouthWest => "south west",
            Self::South => "south",
            Self::SouthEast => "south east",
            Self::East => "east",
            Self::NorthEast => "north east",
        }
    }
}

/// Per-frame trajectory status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryStatus {
    /// Root speed under [`STILL_SPEED`].
    StaysInPlace,
    /// Travelling toward a compass direction.
    Moves(Compass),
}

impl Status for TrajectoryStatus {
    const COUNT: usize = 9;

    fn index(self) -> usize {
        match self {
            Self::StaysInPlace => 0,
            Self::Moves(c) => 1 + c as usize,
        }
    }

    fn from_index(index: usize) -> Option<Self> {
        match index {
            0 => Some(Self::StaysInPlace),
            i if i < Self::COUNT => Some(Self::Moves(Compass::ALL[i - 1])),
            _ => None,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Self::StaysInPlace => "stays in place",
            Self::Moves(c) => c.word(),
        }
    }
}

/// The root's horizontal velocity (m/s) at every frame, a central difference over
/// ±[`TRAJECTORY_HALF_WINDOW`] frames clamped to the clip.
pub fn root_velocities(joints: &[[Vec3; JOINTS]]) -> Vec<Vec3> {
    let last = joints.len().saturating_sub(1);
    (0..joints.len())
        .map(|t| {
            let a = t.saturating_sub(TRAJECTORY_HALF_WINDOW);
            let b = (t + TRAJECTORY_HALF_WINDOW).min(last);
            if b == a {
                return Vec3::ZERO;
            }
            let d = joints[b][0] - joints[a][0];
            Vec3::new(d.x, 0.0, d.z) * (FPS / (b - a) as f32)
        })
        .collect()
}

/// The status of one horizontal velocity.
pub fn trajectory_status(velocity: Vec3) -> TrajectoryStatus {
    let horizontal = Vec3::new(velocity.x, 0.0, velocity.z);
    match Compass::of(horizontal) {
        Some(c) if horizontal.length() >= STILL_SPEED => TrajectoryStatus::Moves(c),
        _ => TrajectoryStatus::StaysInPlace,
    }
}

/// Per-frame trajectory statuses of a clip (T frames → T statuses).
pub fn classify_trajectory(
    joints: &[[Vec3; JOINTS]],
) -> Result<Vec<TrajectoryStatus>, EnhanceError> {
    validate_joints(joints)?;
    Ok(root_velocities(joints)
        .into_iter()
        .map(trajectory_status)
        .collect())
}

/// Whether the root ends back where it started after going somewhere (see [`RETURN_RADIUS`],
/// [`RETURN_MIN_EXCURSION`]); horizontal distances only.
pub fn returns_to_start(joints: &[[Vec3; JOINTS]]) -> bool {
    let (Some(first), Some(last)) = (joints.first(), joints.last()) else {
        return false;
    };
    let horizontal = |p: Vec3| Vec3::new(p.x, 0.0, p.z);
    let start = horizontal(first[0]);
    let excursion = joints
        .iter()
        .map(|pose| horizontal(pose[0]).distance(start))
        .fold(0.0, f32::max);
    excursion >= RETURN_MIN_EXCURSION && horizontal(last[0]).distance(start) <= RETURN_RADIUS
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::status::assert_status_contract;

    #[test]
    fn status_contract() {
        assert_status_contract::<TrajectoryStatus>();
    }

    #[test]
    fn compass_words_follow_design_axes() {
        assert_eq!(Compass::of(Vec3::Z), Some(Compass::North));
        assert_eq!(Compass::of(Vec3::NEG_Z), Some(Compass::South));
        assert_eq!(Compass::of(Vec3::X), Some(Compass::West));
        assert_eq!(Compass::of(Vec3::NEG_X), Some(Compass::East));
        assert_eq!(
            Compass::of(Vec3::new(-1.0, 0.0, 1.0)),
            Some(Compass::NorthEast)
        );
        assert_eq!(
            Compass::of(Vec3::new(1.0, 0.0, -1.0)),
            Some(Compass::SouthWest)
        );
        for c in Compass::ALL {
            assert_eq!(Compass::of(c.direction()), Some(c));
        }
    }

    #[test]
    fn slow_drift_stays_in_place() {
        assert_eq!(
            trajectory_status(Vec3::new(0.05, 0.0, 0.1)),
            TrajectoryStatus::StaysInPlace
        );
        assert_eq!(
            trajectory_status(Vec3::new(0.0, 3.0, 1.0)),
            TrajectoryStatus::Moves(Compass::North)
        );
    }
}
