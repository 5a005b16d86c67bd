//! What to draw and how big, and the checks on a motion before anything is drawn.

use glam::Vec3;
use semboost_motion::limits::{MAX_ABS_COORD_M, MAX_RENDER_FRAMES, MAX_RENDER_PANELS};
use semboost_motion::skeleton::JOINTS;

use crate::RenderError;

/// Largest output side (pixels): GIF frames are limited to 65535 and huge files help nobody.
pub const MAX_SIZE: u32 = semboost_motion::limits::MAX_RENDER_SIZE;
/// Smallest useful output side (pixels): below it the caption is unreadable.
pub const MIN_SIZE: u32 = 96;

/// What to draw and how big.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Width and height of a GIF frame / a strip panel (pixels).
    pub size: u32,
    pub fps: f32,
    pub caption: Option<String>,
}

impl RenderOptions {
    pub fn check(&self) -> Result<(), RenderError> {
        if !(MIN_SIZE..=MAX_SIZE).contains(&self.size) {
            return Err(RenderError::invalid(format!(
                "--size must be between {MIN_SIZE} and {MAX_SIZE} pixels, got {}",
                self.size
            )));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 100.0) {
            return Err(RenderError::invalid(format!(
                "--fps must be in (0, 100], got {}",
                self.fps
            )));
        }
        Ok(())
    }
}

/// A strip has 1..=[`MAX_RENDER_PANELS`] panels.
pub fn check_panels(panels: usize) -> Result<(), RenderError> {
    if !(1..=MAX_RENDER_PANELS).contains(&panels) {
        return Err(RenderError::invalid(format!(
            "--panels must be between 1 and {MAX_RENDER_PANELS}, got {panels}"
        )));
    }
    Ok(())
}

/// A motion can be drawn: some frames, at most [`MAX_RENDER_FRAMES`], finite, in metres.
pub(crate) fn check_joints(joints: &[[Vec3; JOINTS]]) -> Result<(), RenderError> {
    let invalid = |m: String| Err(RenderError::invalid(m));
    if joints.is_empty() {
        return invalid("the motion has no frames".into());
    }
    if joints.len() > MAX_RENDER_FRAMES {
        return invalid(format!(
            "the motion has {} frames; render draws at most {MAX_RENDER_FRAMES} (cut it first)",
            joints.len()
        ));
    }
    if let Some(t) = joints.iter().position(|f| f.iter().any(|p| !p.is_finite())) {
        return invalid(format!("non-finite joint position at frame {t}"));
    }
    if let Some(t) = joints
        .iter()
        .position(|f| f.iter().any(|p| p.abs().max_element() > MAX_ABS_COORD_M))
    {
        return invalid(format!(
            "joint coordinate beyond ±{MAX_ABS_COORD_M} m at frame {t}: is the file in metres?"
        ));
    }
    Ok(())
}
