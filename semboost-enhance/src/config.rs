//! Which parts to describe and how coarsely.

use glam::Vec3;

use super::head::T2M_REST_HEAD_DIRECTION;
use crate::error::EnhanceError;
use crate::part::Part;

/// One status per this many frames (paper §3.1: down-sampling by 10, i.e. 0.5 s at 20 fps).
pub const DEFAULT_STEP: usize = 10;

/// Runs shorter than this many frames are flicker: a quarter second (half a step) is shorter
/// than any deliberate pose and longer than a classifier wobble at a threshold.
pub const DEFAULT_MIN_RUN_FRAMES: usize = 5;

/// Settings of the enhancement.
#[derive(Debug, Clone, PartialEq)]
pub struct EnhanceConfig {
    /// Frames per down-sampled status ([`DEFAULT_STEP`]).
    pub step: usize,
    /// Shortest run (frames) kept before down-sampling ([`DEFAULT_MIN_RUN_FRAMES`]); 0 or 1
    /// keeps everything.
    pub min_run_frames: usize,
    /// Parts to describe, in caption order ([`Part::CAPTION`] by default).
    pub parts: Vec<Part>,
    /// Neutral neck→head direction (body coordinates) for the positions-only head estimate; see
    /// [`super::head`].
    pub head_rest_direction: Vec3,
}

impl Default for EnhanceConfig {
    fn default() -> Self {
        Self {
            step: DEFAULT_STEP,
            min_run_frames: DEFAULT_MIN_RUN_FRAMES,
            parts: Part::CAPTION.to_vec(),
            head_rest_direction: T2M_REST_HEAD_DIRECTION,
        }
    }
}

impl EnhanceConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), EnhanceError> {
        if self.step == 0 {
            return Err(EnhanceError::Config("step must be at least 1 frame".into()));
        }
        let rest = self.head_rest_direction;
        if !rest.is_finite() || rest.length_squared() < 1e-12 {
            return Err(EnhanceError::Config(format!(
                "head rest direction {rest} is not a non-zero finite vector"
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_lists() {
        assert_eq!(
            Part::parse_list("left_forearm, trajectory,head,trajectory").unwrap(),
            vec![Part::Trajectory, Part::Head, Part::LeftForearm]
        );
        assert!(matches!(
            Part::parse_list("tail"),
            Err(EnhanceError::UnknownPart(_))
        ));
        for p in Part::ALL {
            assert_eq!(p.name().parse::<Part>().unwrap(), p);
        }
    }
}
