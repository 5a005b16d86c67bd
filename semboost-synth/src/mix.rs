//! Which program distribution a procedural dataset draws from: the HumanML3D-like full mix,
//! the demo mix, the everyday mix or the compass mix, with the caption vocabulary each one is
//! worded in.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::action::{Program, MAX_FRAMES, MIN_FRAMES};
use crate::compass::sample_compass_program;
use crate::demo::sample_demo_program;
use crate::everyday::sample_everyday_program;
use crate::wording::Wording;

/// Which program distribution a dataset draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mix {
    /// The HumanML3D-like mix of [`crate::action::sample_program`] (40..=199 frames).
    #[default]
    Full,
    /// The demo mix of [`crate::demo`], every clip `MIN_FRAMES..=max_frames` frames long.
    Demo { max_frames: usize },
    /// The everyday mix of [`crate::everyday`] (richer wordings, six captions per clip), every
    /// clip `MIN_FRAMES..=max_frames` frames long.
    Everyday { max_frames: usize },
    /// The compass mix of [`crate::compass`]: the everyday mix with multi-leg travel paths and
    /// the left forearm's statuses filled in (issue #37), in the everyday wording.
    Compass { max_frames: usize },
}

impl Mix {
    /// Draws one program.
    pub fn sample(self, rng: &mut impl Rng) -> Program {
        match self {
            Mix::Full => crate::action::sample_program(rng),
            Mix::Demo { max_frames } => sample_demo_program(rng, max_frames),
            Mix::Everyday { max_frames } => sample_everyday_program(rng, max_frames),
            Mix::Compass { max_frames } => sample_compass_program(rng, max_frames),
        }
    }

    /// The caption vocabulary of the mix's clips.
    pub fn wording(self) -> Wording {
        match self {
            Mix::Full | Mix::Demo { .. } => Wording::Classic,
            Mix::Everyday { .. } | Mix::Compass { .. } => Wording::Everyday,
        }
    }

    /// The mix's name in configs (`[data] synth.mix`).
    pub fn name(self) -> &'static str {
        match self {
            Mix::Full => "full",
            Mix::Demo { .. } => "demo",
            Mix::Everyday { .. } => "everyday",
            Mix::Compass { .. } => "compass",
        }
    }

    /// A problem with the parameters, if any.
    pub fn check(self) -> Result<(), String> {
        match self {
            Mix::Demo { max_frames }
            | Mix::Everyday { max_frames }
            | Mix::Compass { max_frames }
                if !(MIN_FRAMES..=MAX_FRAMES).contains(&max_frames) =>
            {
                Err(format!(
                    "{} mix: max_frames must lie in {MIN_FRAMES}..={MAX_FRAMES}, got {max_frames}",
                    self.name()
                ))
            }
            _ => Ok(()),
        }
    }
}
