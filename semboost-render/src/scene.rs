//! The fixed picture of a clip: an orthographic camera fitted to every frame (elevated,
//! three-quarter view, so travel shows as movement across the picture), the floor grid, the
//! root's trail, the caption banner and the stick figure (left limbs blue, right limbs red).

use glam::{Vec2, Vec3};
use semboost_motion::skeleton::{JOINTS, KINEMATIC_CHAIN};

use crate::canvas::{color, wrap, Canvas, GLYPH};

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

/// Orthographic camera fitted to a clip.
pub(crate) struct Camera {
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
pub(crate) struct Scene {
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
    pub(crate) fn new(joints: &[[Vec3; JOINTS]], size: u32, caption: Option<&str>) -> Self {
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

    pub(crate) fn banner_height(lines: usize, scale: u32) -> u32 {
        if lines == 0 {
            0
        } else {
            (lines as u32 * (GLYPH + 3) + 6) * scale
        }
    }

    pub(crate) fn draw_grid(&self, c: &mut Canvas) {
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

    pub(crate) fn draw_trail(&self, c: &mut Canvas, joints: &[[Vec3; JOINTS]], upto: usize) {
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
    pub(crate) fn draw_figure(&self, c: &mut Canvas, pose: &[Vec3; JOINTS], faded: bool) {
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

    pub(crate) fn draw_clock(&self, c: &mut Canvas, t: usize, fps: f32) {
        let s = self.text_scale;
        let label = format!("{:5.2} s", t as f32 / fps);
        let y = self.height as i64 - ((GLYPH + 4) * s) as i64;
        c.text((GLYPH * s / 2) as i64, y, &label, s, color::TEXT);
    }

    pub(crate) fn frame(&self, joints: &[[Vec3; JOINTS]], t: usize, fps: f32) -> Canvas {
        let mut c = Canvas::new(self.width, self.height);
        self.draw_grid(&mut c);
        self.draw_trail(&mut c, joints, t);
        self.draw_figure(&mut c, &joints[t], false);
        self.draw_title(&mut c);
        self.draw_clock(&mut c, t, fps);
        c
    }
}
