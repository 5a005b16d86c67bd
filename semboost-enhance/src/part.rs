//! The body parts Semantic Enhancement describes, and their names on the command line.

use std::str::FromStr;

use crate::error::EnhanceError;

/// A body part the enhancement can describe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    Trajectory,
    BodyDirection,
    Head,
    LeftHand,
    RightHand,
    LeftForearm,
}

impl Part {
    /// Every part, in caption order.
    pub const ALL: [Part; 6] = [
        Self::Trajectory,
        Self::BodyDirection,
        Self::Head,
        Self::LeftHand,
        Self::RightHand,
        Self::LeftForearm,
    ];

    /// The parts of the paper's caption grammar (docs/design.md §Enhancement).
    pub const CAPTION: [Part; 3] = [Self::Trajectory, Self::Head, Self::LeftForearm];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trajectory => "trajectory",
            Self::BodyDirection => "body_direction",
            Self::Head => "head",
            Self::LeftHand => "left_hand",
            Self::RightHand => "right_hand",
            Self::LeftForearm => "left_forearm",
        }
    }

    /// Parses a comma-separated list ("trajectory,head"), sorted into caption order and
    /// without duplicates.
    pub fn parse_list(list: &str) -> Result<Vec<Part>, EnhanceError> {
        let mut parts = list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(Part::from_str)
            .collect::<Result<Vec<_>, _>>()?;
        parts.sort();
        parts.dedup();
        Ok(parts)
    }
}

impl FromStr for Part {
    type Err = EnhanceError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Part::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| EnhanceError::UnknownPart(s.to_string()))
    }
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
