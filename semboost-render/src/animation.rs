//! The animated GIF of a motion (issue #4): one frame per motion frame at the motion's fps, with
//! the ground grid, the root's trail and the caption as a title.

use std::path::Path;

use glam::Vec3;
use semboost_motion::skeleton::JOINTS;

use crate::canvas::palette_rgb;
use crate::options::check_joints;
use crate::scene::Scene;
use crate::{write_file, RenderError, RenderOptions};

/// GIF bytes of the animation.
pub fn gif_bytes(
    joints: &[[Vec3; JOINTS]],
    options: &RenderOptions,
) -> Result<Vec<u8>, RenderError> {
    options.check()?;
    check_joints(joints)?;
    let scene = Scene::new(joints, options.size, options.caption.as_deref());
    let side = options.size as u16;
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, side, side, &palette_rgb())?;
        enc.set_repeat(gif::Repeat::Infinite)?;
        let delay = (100.0 / options.fps).round().max(1.0) as u16;
        for t in 0..joints.len() {
            let canvas = scene.frame(joints, t, options.fps);
            let mut frame = gif::Frame::from_indexed_pixels(side, side, canvas.pixels, None);
            frame.delay = delay;
            enc.write_frame(&frame)?;
        }
    }
    Ok(out)
}

/// Writes the animated GIF atomically.
pub fn render_gif(
    joints: &[[Vec3; JOINTS]],
    options: &RenderOptions,
    out: &Path,
) -> Result<(), RenderError> {
    let bytes = gif_bytes(joints, options)?;
    write_file(out, &bytes)
}
