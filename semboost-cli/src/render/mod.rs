//! Stick-figure rendering of a motion (issue #4): an animated GIF with a ground grid, the root's
//! trail and the caption as a title, and a keyframe strip PNG in the style of the paper's
//! figures (poses at evenly spaced times, each panel with the path walked so far).
//!
//! One fixed orthographic camera per clip (elevated, three-quarter view) fitted to every frame,
//! so travel shows as movement across the picture. Left limbs are blue, right limbs red.

pub mod canvas;

use std::path::Path;

use anyhow::{bail, Context};
use glam::{Vec2, Vec3};
use semboost_enhance::io::atomic_write;
use semboost_enhance::limits::{MAX_ABS_COORD_M, MAX_RENDER_FRAMES, MAX_RENDER_PANELS};
use semboost_enhance::skeleton::{JOINTS, KINEMATIC_CHAIN};

use canvas::{color, palette_rgb, wrap, Canvas, GLYPH};

/// Camera azimuth (degrees about +Y from +Z) and elevation: a three-quarter view from the front
/// left of the canonical facing, high enough to see the floor grid.
const AZIMUTH_DEG: f32 = 35.0;
const ELEVATION_DEG: f32 = 22.0;
/// Grid spacing on the floor (m) for a clip of a few metres; doubled until a floor side has at
/// most [`MAX_GRID_LINES`] lines, so a long walk draws a coarser grid instead of thousands of lines.
const GRID_STEP_M: f32 = 0.5;
const MAX_GRID_LINES: f32 = 48.0;
/// Extra floor shown around the motion (m).
const GRID_MARGIN_M: f32 = 0.75;
/// Largest output side (pixels): GIF frames are limited to 65535 and huge files help nobody.
pub const MAX_SIZE: u32 = semboost_enhance::limits::MAX_RENDER_SIZE;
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
    pub fn check(&self) -> anyhow::Result<()> {
        if !(MIN_SIZE..=MAX_SIZE).contains(&self.size) {
            bail!(
                "--size must be between {MIN_SIZE} and {MAX_SIZE} pixels, got {}",
                self.size
            );
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 100.0) {
            bail!("--fps must be in (0, 100], got {}", self.fps);
        }
        Ok(())
    }
}

/// Orthographic camera fitted to a clip.
struct Camera {
    right: Vec3,
    up: Vec3,
    scale: f32,
    offset: Vec2,
}

impl Camera {
    fn fit(joints: &[[Vec3; JOINTS]], floor: &[Vec3], width: f32, top: f32, height: f32) -> Self {
        let (az, el) = (AZIMUTH_DEG.to_radians(), ELEVATION_DEG.to_radians());
        let view = Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let right = Vec3::Y.cross(view).normalize();
        let up = view.cross(right);
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for p in joints.iter().flatten().chain(floor) {
            let q = Vec2::new(p.dot(right), p.dot(up));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let span = (hi - lo).max(Vec2::splat(0.1));
        let margin = 0.06 * width;
        let scale = ((width - 2.0 * margin) / span.x).min((height - 2.0 * margin) / span.y);
        let center = (lo + hi) / 2.0;
        let offset =
            Vec2::new(width / 2.0, top + height / 2.0) - Vec2::new(center.x, -center.y) * scale;
        Self {
            right,
            up,
            scale,
            offset,
        }
    }

    fn project(&self, p: Vec3) -> [f32; 2] {
        let q = Vec2::new(p.dot(self.right), -p.dot(self.up)) * self.scale + self.offset;
        [q.x, q.y]
    }

    /// Distance along the view direction (larger = nearer the camera).
    fn depth(&self, p: Vec3) -> f32 {
        p.dot(self.right.cross(self.up))
    }
}

/// The grid step for a floor of `side` metres (the longer side of the footprint).
fn grid_step(side: f32) -> f32 {
    let mut step = GRID_STEP_M;
    while side / step > MAX_GRID_LINES {
        step *= 2.0;
    }
    step
}

/// Floor grid corners covering the clip's footprint, and the grid step.
fn floor_extent(joints: &[[Vec3; JOINTS]]) -> (Vec2, Vec2, f32) {
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for p in joints.iter().flatten() {
        lo = lo.min(Vec2::new(p.x, p.z));
        hi = hi.max(Vec2::new(p.x, p.z));
    }
    let step = grid_step((hi - lo).max_element() + 2.0 * GRID_MARGIN_M);
    let snap = |v: f32, up: bool| {
        let s = v / step;
        (if up { s.ceil() } else { s.floor() }) * step
    };
    (
        Vec2::new(
            snap(lo.x - GRID_MARGIN_M, false),
            snap(lo.y - GRID_MARGIN_M, false),
        ),
        Vec2::new(
            snap(hi.x + GRID_MARGIN_M, true),
            snap(hi.y + GRID_MARGIN_M, true),
        ),
        step,
    )
}

/// Everything fixed over a clip: camera, floor, title lines, layout.
struct Scene {
    camera: Camera,
    floor: (Vec2, Vec2),
    grid_step: f32,
    floor_y: f32,
    title: Vec<String>,
    text_scale: u32,
    width: u32,
    height: u32,
    line_width: f32,
}

impl Scene {
    fn new(joints: &[[Vec3; JOINTS]], size: u32, caption: Option<&str>) -> Self {
        let text_scale = if size >= 360 { 2 } else { 1 };
        let chars = (size / (GLYPH * text_scale)).saturating_sub(2) as usize;
        let title = caption.map_or_else(Vec::new, |c| wrap(c, chars, 3));
        let banner = Self::banner_height(title.len(), text_scale);
        let (lo, hi, grid_step) = floor_extent(joints);
        let floor = (lo, hi);
        let floor_y = joints
            .iter()
            .flatten()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min)
            .min(0.0);
        let corners = [
            Vec3::new(floor.0.x, floor_y, floor.0.y),
            Vec3::new(floor.1.x, floor_y, floor.0.y),
            Vec3::new(floor.0.x, floor_y, floor.1.y),
            Vec3::new(floor.1.x, floor_y, floor.1.y),
        ];
        let camera = Camera::fit(
            joints,
            &corners,
            size as f32,
            banner as f32,
            (size - banner) as f32,
        );
        Self {
            camera,
            floor,
            grid_step,
            floor_y,
            title,
            text_scale,
            width: size,
            height: size,
            line_width: (size as f32 / 120.0).max(2.0),
        }
    }

    fn banner_height(lines: usize, scale: u32) -> u32 {
        if lines == 0 {
            0
        } else {
            (lines as u32 * (GLYPH + 3) + 6) * scale
        }
    }

    fn draw_grid(&self, c: &mut Canvas) {
        let (lo, hi) = self.floor;
        let y = self.floor_y;
        let step = self.grid_step;
        let n_x = ((hi.x - lo.x) / step).round() as i32;
        let n_z = ((hi.y - lo.y) / step).round() as i32;
        let w = (self.line_width / 3.0).max(1.0);
        for i in 0..=n_x {
            let x = lo.x + i as f32 * step;
            let col = if x.abs() < 1e-3 {
                color::AXIS
            } else {
                color::GRID
            };
            let a = self.camera.project(Vec3::new(x, y, lo.y));
            let b = self.camera.project(Vec3::new(x, y, hi.y));
            c.line(a, b, w, col);
        }
        for i in 0..=n_z {
            let z = lo.y + i as f32 * step;
            let col = if z.abs() < 1e-3 {
                color::AXIS
            } else {
                color::GRID
            };
            let a = self.camera.project(Vec3::new(lo.x, y, z));
            let b = self.camera.project(Vec3::new(hi.x, y, z));
            c.line(a, b, w, col);
        }
    }

    fn draw_trail(&self, c: &mut Canvas, joints: &[[Vec3; JOINTS]], upto: usize) {
        let ground = |p: Vec3| self.camera.project(Vec3::new(p.x, self.floor_y, p.z));
        for t in 1..=upto.min(joints.len() - 1) {
            c.line(
                ground(joints[t - 1][0]),
                ground(joints[t][0]),
                self.line_width * 0.6,
                color::TRAIL,
            );
        }
    }

    /// Shadow on the floor and the figure, far bones first.
    fn draw_figure(&self, c: &mut Canvas, pose: &[Vec3; JOINTS], faded: bool) {
        let shadow = |p: Vec3| self.camera.project(Vec3::new(p.x, self.floor_y, p.z));
        let mut bones: Vec<(f32, usize, usize, u8)> = Vec::new();
        for (k, chain) in KINEMATIC_CHAIN.iter().enumerate() {
            let col = match (k, faded) {
                (1 | 4, false) => color::LEFT,
                (0 | 3, false) => color::RIGHT,
                (_, false) => color::CENTER,
                (1 | 4, true) => color::LEFT_FADED,
                (0 | 3, true) => color::RIGHT_FADED,
                (_, true) => color::CENTER_FADED,
            };
            for pair in chain.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                if !faded {
                    c.line(
                        shadow(pose[a]),
                        shadow(pose[b]),
                        self.line_width,
                        color::SHADOW,
                    );
                }
                let depth = self.camera.depth((pose[a] + pose[b]) / 2.0);
                bones.push((depth, a, b, col));
            }
        }
        bones.sort_by(|x, y| x.0.total_cmp(&y.0));
        for (_, a, b, col) in bones {
            c.line(
                self.camera.project(pose[a]),
                self.camera.project(pose[b]),
                self.line_width,
                col,
            );
        }
        let head = self.camera.project(pose[15]);
        let head_col = if faded {
            color::CENTER_FADED
        } else {
            color::CENTER
        };
        c.disc(head[0], head[1], self.line_width * 2.2, head_col);
        if !faded {
            for p in pose {
                let q = self.camera.project(*p);
                c.disc(q[0], q[1], self.line_width * 0.55, color::JOINT);
            }
        }
    }

    fn draw_title(&self, c: &mut Canvas) {
        if self.title.is_empty() {
            return;
        }
        let s = self.text_scale;
        let h = Self::banner_height(self.title.len(), s);
        c.fill_rect(0, 0, self.width as i64, h as i64, color::BANNER);
        for (i, line) in self.title.iter().enumerate() {
            let y = (3 + i as u32 * (GLYPH + 3)) * s;
            c.text(
                (GLYPH * s) as i64,
                y as i64 + s as i64,
                line,
                s,
                color::TEXT,
            );
        }
    }

    fn draw_clock(&self, c: &mut Canvas, t: usize, fps: f32) {
        let s = self.text_scale;
        let label = format!("{:5.2} s", t as f32 / fps);
        let y = self.height as i64 - ((GLYPH + 4) * s) as i64;
        c.text((GLYPH * s / 2) as i64, y, &label, s, color::TEXT);
    }

    fn frame(&self, joints: &[[Vec3; JOINTS]], t: usize, fps: f32) -> Canvas {
        let mut c = Canvas::new(self.width, self.height);
        self.draw_grid(&mut c);
        self.draw_trail(&mut c, joints, t);
        self.draw_figure(&mut c, &joints[t], false);
        self.draw_title(&mut c);
        self.draw_clock(&mut c, t, fps);
        c
    }
}

fn check_joints(joints: &[[Vec3; JOINTS]]) -> anyhow::Result<()> {
    if joints.is_empty() {
        bail!("the motion has no frames");
    }
    if joints.len() > MAX_RENDER_FRAMES {
        bail!(
            "the motion has {} frames; render draws at most {MAX_RENDER_FRAMES} (cut it first)",
            joints.len()
        );
    }
    if let Some(t) = joints.iter().position(|f| f.iter().any(|p| !p.is_finite())) {
        bail!("non-finite joint position at frame {t}");
    }
    if let Some(t) = joints
        .iter()
        .position(|f| f.iter().any(|p| p.abs().max_element() > MAX_ABS_COORD_M))
    {
        bail!("joint coordinate beyond ±{MAX_ABS_COORD_M} m at frame {t}: is the file in metres?");
    }
    Ok(())
}

/// GIF bytes of the animation.
pub fn gif_bytes(joints: &[[Vec3; JOINTS]], options: &RenderOptions) -> anyhow::Result<Vec<u8>> {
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
) -> anyhow::Result<()> {
    let bytes = gif_bytes(joints, options)?;
    write_file(out, &bytes)
}

/// A strip has 1..=[`MAX_RENDER_PANELS`] panels.
pub fn check_panels(panels: usize) -> anyhow::Result<()> {
    if !(1..=MAX_RENDER_PANELS).contains(&panels) {
        bail!("--panels must be between 1 and {MAX_RENDER_PANELS}, got {panels}");
    }
    Ok(())
}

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
) -> anyhow::Result<Canvas> {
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
pub fn png_bytes(canvas: &Canvas) -> anyhow::Result<Vec<u8>> {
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
) -> anyhow::Result<()> {
    let canvas = strip_canvas(joints, options, panels)?;
    write_file(out, &png_bytes(&canvas)?)
}

fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    atomic_write(path, |w| std::io::Write::write_all(w, bytes))
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use semboost_enhance::synth::generate_clip;

    fn options() -> RenderOptions {
        RenderOptions {
            size: 160,
            fps: 20.0,
            caption: Some("a person walks forward, then turns left and waves.".into()),
        }
    }

    #[test]
    fn gif_decodes_with_one_frame_per_motion_frame() {
        let clip = generate_clip(1, 2);
        let joints = &clip.joints[..30];
        let bytes = gif_bytes(joints, &options()).unwrap();
        let mut decoder = gif::DecodeOptions::new()
            .read_info(bytes.as_slice())
            .unwrap();
        assert_eq!((decoder.width(), decoder.height()), (160, 160));
        let mut frames = 0;
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.delay, 5);
            frames += 1;
        }
        assert_eq!(frames, 30);
    }

    #[test]
    fn strip_png_has_one_panel_per_keyframe() {
        let clip = generate_clip(1, 3);
        let canvas = strip_canvas(&clip.joints, &options(), 4).unwrap();
        let side = 160 * 2 / 3;
        assert_eq!(canvas.width, side * 4);
        let png = png_bytes(&canvas).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // Every panel shows a figure.
        for p in 0..4 {
            let figure = (0..canvas.height).any(|y| {
                (p * side..(p + 1) * side)
                    .any(|x| canvas.pixels[(y * canvas.width + x) as usize] == color::LEFT)
            });
            assert!(figure, "panel {p}");
        }
    }

    #[test]
    fn keyframes_are_spread_and_include_the_ends() {
        assert_eq!(keyframes(100, 5), vec![0, 25, 50, 74, 99]);
        assert_eq!(keyframes(3, 8), vec![0, 1, 2]);
        assert_eq!(keyframes(10, 1), vec![5]);
    }

    #[test]
    fn bad_options_and_motions_are_errors() {
        let clip = generate_clip(1, 1);
        let mut o = options();
        o.size = 10;
        semboost_enhance::assert_err!(gif_bytes(&clip.joints, &o), Err(e) if e.to_string().contains("--size must be between 96 and 2048 pixels, got 1"));
        semboost_enhance::assert_err!(gif_bytes(&[], &options()), Err(e) if e.to_string().contains("the motion has no frames"));
        let mut nan = clip.joints.clone();
        nan[3][4].x = f32::NAN;
        semboost_enhance::assert_err!(gif_bytes(&nan, &options()), Err(e) if e.to_string().contains("non-finite joint position at frame 3"));
    }
}
