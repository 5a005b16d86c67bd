//! The keyframe strip PNG of a motion, in the style of the paper's figures: poses at evenly
//! spaced times, each panel with the path walked so far and earlier poses as faded ghosts.

use std::path::Path;

use glam::Vec3;
use semboost_motion::skeleton::JOINTS;

use crate::canvas::{color, wrap, Canvas, GLYPH};
use crate::options::{check_joints, check_panels, MIN_SIZE};
use crate::scene::Scene;
use crate::{write_file, RenderError, RenderOptions};

/// Frames shown in a strip of `panels` panels: evenly spaced, first and last included.
pub fn keyframes(frames: usize, panels: usize) -> Vec<usize> {
    let panels = panels.clamp(1, frames.max(1));
    if panels == 1 {
        return vec![frames / 2];
    }
    (0..panels)
        .map(|i| (i * (frames - 1) + (panels - 1) / 2) / (panels - 1))
        .collect()
}

/// The keyframe strip: `panels` panels side by side, the caption across the top, each panel
/// with earlier keyframes as faded ghosts and the path so far.
pub fn strip_canvas(
    joints: &[[Vec3; JOINTS]],
    options: &RenderOptions,
    panels: usize,
) -> Result<Canvas, RenderError> {
    options.check()?;
    check_joints(joints)?;
    check_panels(panels)?;
    let side = (options.size * 2 / 3).max(MIN_SIZE);
    let keys = keyframes(joints.len(), panels);
    let scene = Scene::new(joints, side, None);
    let s = if side * keys.len() as u32 >= 720 {
        2
    } else {
        1
    };
    let chars = (side * keys.len() as u32 / (GLYPH * s)).saturating_sub(2) as usize;
    let title = options
        .caption
        .as_deref()
        .map_or_else(Vec::new, |c| wrap(c, chars, 2));
    let banner = Scene::banner_height(title.len(), s);
    let mut strip = Canvas::new(side * keys.len() as u32, side + banner);
    for (i, &t) in keys.iter().enumerate() {
        let mut panel = Canvas::new(side, side);
        scene.draw_grid(&mut panel);
        scene.draw_trail(&mut panel, joints, t);
        for &earlier in &keys[..i] {
            scene.draw_figure(&mut panel, &joints[earlier], true);
        }
        scene.draw_figure(&mut panel, &joints[t], false);
        scene.draw_clock(&mut panel, t, options.fps);
        // Panel border.
        panel.fill_rect(side as i64 - 1, 0, 1, side as i64, color::GRID);
        strip.blit(&panel, i as u32 * side, banner);
    }
    crop_empty_rows(&mut strip, banner);
    if !title.is_empty() {
        strip.fill_rect(0, 0, strip.width as i64, banner as i64, color::BANNER);
        for (i, line) in title.iter().enumerate() {
            let y = (3 + i as u32 * (GLYPH + 3)) * s;
            strip.text((GLYPH * s) as i64, (y + s) as i64, line, s, color::TEXT);
        }
    }
    Ok(strip)
}

/// Removes background-only rows below the banner (the camera fits a wide path into square
/// panels), keeping a small margin and the clock line at the bottom of each panel.
fn crop_empty_rows(canvas: &mut Canvas, banner: u32) {
    let w = canvas.width as usize;
    let row_used = |y: u32| {
        let row = &canvas.pixels[y as usize * w..(y as usize + 1) * w];
        row.iter()
            .any(|&p| p != color::BACKGROUND && p != color::GRID)
    };
    let clock_rows = GLYPH * 3;
    let body_end = canvas.height.saturating_sub(clock_rows);
    let Some(first) = (banner..body_end).find(|&y| row_used(y)) else {
        return;
    };
    let last = (first..body_end)
        .rev()
        .find(|&y| row_used(y))
        .unwrap_or(first);
    let margin = GLYPH * 2;
    let top = first.saturating_sub(margin).max(banner);
    let bottom = (last + margin).min(body_end);
    let mut rows: Vec<u8> = canvas.pixels[..banner as usize * w].to_vec();
    rows.extend_from_slice(&canvas.pixels[top as usize * w..bottom as usize * w]);
    rows.extend_from_slice(&canvas.pixels[body_end as usize * w..]);
    canvas.height = (rows.len() / w) as u32;
    canvas.pixels = rows;
}

/// PNG bytes of a canvas.
pub fn png_bytes(canvas: &Canvas) -> Result<Vec<u8>, RenderError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out).write_image(
        &canvas.to_rgb(),
        canvas.width,
        canvas.height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}

/// Writes the keyframe strip PNG atomically.
pub fn render_strip(
    joints: &[[Vec3; JOINTS]],
    options: &RenderOptions,
    panels: usize,
    out: &Path,
) -> Result<(), RenderError> {
    let canvas = strip_canvas(joints, options, panels)?;
    write_file(out, &png_bytes(&canvas)?)
}
