//! Root trajectory of a program: the pelvis's horizontal path and the body heading per frame.
//!
//! Heading ψ is a yaw about +Y; forward is `(sin ψ, 0, cos ψ)` so ψ = 0 faces +Z and a positive
//! change turns the person to their left (+X is their left at ψ = 0, docs/design.md §Motion).

use glam::{Vec2, Vec3};

use super::action::{Action, ActionKind, Program};
use semboost_motion::skeleton::FPS;
use semboost_motion::smoothing::smooth_f32 as gaussian_smooth;

/// Seconds over which a travelling segment speeds up from standing.
const RAMP_UP_S: f32 = 0.6;
/// Seconds over which it slows down to a stop (about one gait cycle: the last steps close up).
const RAMP_DOWN_S: f32 = 0.9;
/// Smoothing of velocities across segment boundaries (frames); removes speed jumps between gaits.
const VELOCITY_SMOOTH_SIGMA: f32 = 2.5;
/// Seconds over which the speed changes from one travelling gait to the next.
const GAIT_CHANGE_S: f32 = 0.9;
/// Part of a turn segment at each end spent stepping without turning (weight shift).
const TURN_MARGIN: f32 = 0.12;

/// Horizontal root position and heading per frame.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Root position on the floor plane, `(x, z)`.
    pub xz: Vec<Vec2>,
    /// Heading ψ (radians).
    pub heading: Vec<f32>,
}

impl Trajectory {
    /// Forward unit vector at frame `t`.
    pub fn forward(&self, t: usize) -> Vec3 {
        forward(self.heading[t])
    }

    /// A point `right` metres to the person's right and `fwd` metres ahead of the root at `t`.
    pub fn body_point(&self, t: usize, right: f32, fwd: f32) -> Vec2 {
        let psi = self.heading[t];
        let f = Vec2::new(psi.sin(), psi.cos());
        let r = Vec2::new(-psi.cos(), psi.sin());
        self.xz[t] + r * right + f * fwd
    }
}

/// Forward unit vector of heading ψ.
pub fn forward(psi: f32) -> Vec3 {
    Vec3::new(psi.sin(), 0.0, psi.cos())
}

/// Integrates the program's body-frame velocities and yaw rates from `start_xz`, `start_heading`.
pub fn plan_trajectory(program: &Program, start_xz: Vec2, start_heading: f32) -> Trajectory {
    let n = program.frames;
    let mut v_fwd = vec![0.0f32; n];
    let mut v_right = vec![0.0f32; n];
    let mut yaw_rate = vec![0.0f32; n];
    for (i, seg) in program.segments.iter().enumerate() {
        let prev = i.checked_sub(1).map(|p| &program.segments[p].action);
        let prev_travels = prev.is_some_and(|a| a.kind().is_travelling());
        let next_travels = program
            .segments
            .get(i + 1)
            .is_some_and(|s| s.action.kind().is_travelling());
        let (vf, vr) = body_velocity(&seg.action);
        let (pf, pr) = prev.map_or((0.0, 0.0), body_velocity);
        for u in 0..seg.frames {
            let t = seg.start + u;
            let s = (u as f32 + 0.5) / seg.frames as f32;
            let env = travel_envelope(u, seg.frames, prev_travels, next_travels);
            // From one gait to another the speed changes gradually, like a person speeding up.
            let w = if prev_travels {
                smoothstep(u as f32 / (GAIT_CHANGE_S * FPS))
            } else {
                1.0
            };
            match &seg.action {
                Action::Travel { curve_deg, .. } => {
                    yaw_rate[t] = curve_deg.to_radians() / seg.frames as f32 * env.sqrt();
                }
                Action::Turn { side, degrees } => {
                    yaw_rate[t] =
                        side.sign() * degrees.to_radians() * turn_rate(s) / seg.frames as f32;
                }
                Action::Circle { side, .. } => {
                    // Rescaled to exactly one turn below, like a turn's angle.
                    yaw_rate[t] = side.sign() * std::f32::consts::TAU / seg.frames as f32 * env;
                }
                _ => {}
            }
            if seg.action.kind().is_travelling() {
                v_fwd[t] = (pf + (vf - pf) * w) * env;
                v_right[t] = (pr + (vr - pr) * w) * env;
            }
        }
    }
    let v_fwd = gaussian_smooth(&v_fwd, VELOCITY_SMOOTH_SIGMA);
    let v_right = gaussian_smooth(&v_right, VELOCITY_SMOOTH_SIGMA);
    let yaw_rate = smooth_keeping_turns(program, &yaw_rate);
    let mut xz = Vec::with_capacity(n);
    let mut heading = Vec::with_capacity(n);
    let (mut p, mut psi) = (start_xz, start_heading);
    for t in 0..n {
        xz.push(p);
        heading.push(psi);
        let f = Vec2::new(psi.sin(), psi.cos());
        let r = Vec2::new(-psi.cos(), psi.sin());
        p += (f * v_fwd[t] + r * v_right[t]) / FPS;
        psi += yaw_rate[t];
    }
    Trajectory { xz, heading }
}

/// Body-frame (forward, rightward) velocity of a travelling action (m/s).
fn body_velocity(action: &Action) -> (f32, f32) {
    match action {
        Action::Travel { speed_mps, .. } | Action::Circle { speed_mps, .. } => (*speed_mps, 0.0),
        Action::Sidestep { side, speed_mps } => (0.0, -side.sign() * speed_mps),
        Action::WalkBackwards { speed_mps, .. } => (-speed_mps, 0.0),
        _ => (0.0, 0.0),
    }
}

/// 0..1 speed envelope of a travelling segment: ramps where it starts or ends from standing.
fn travel_envelope(u: usize, frames: usize, prev_travels: bool, next_travels: bool) -> f32 {
    let t = u as f32 / FPS;
    let left = (frames - u) as f32 / FPS;
    let up = if prev_travels {
        1.0
    } else {
        smoothstep((t / RAMP_UP_S).min(1.0))
    };
    let down = if next_travels {
        1.0
    } else {
        smoothstep(((left - 0.35) / RAMP_DOWN_S).clamp(0.0, 1.0))
    };
    up * down
}

/// Normalised turning speed over a turn segment (integrates to 1 over s ∈ 0..1).
fn turn_rate(s: f32) -> f32 {
    let inner = 1.0 - 2.0 * TURN_MARGIN;
    let x = (s - TURN_MARGIN) / inner;
    if !(0.0..=1.0).contains(&x) {
        return 0.0;
    }
    2.0 * (std::f32::consts::PI * x).sin().powi(2) / inner
}

/// Yaw rates smoothed like velocities, then rescaled per turn (and circle) segment so the stated
/// angle is exactly what the person turns.
fn smooth_keeping_turns(program: &Program, yaw_rate: &[f32]) -> Vec<f32> {
    let mut out = gaussian_smooth(yaw_rate, VELOCITY_SMOOTH_SIGMA);
    for seg in &program.segments {
        if !matches!(seg.action.kind(), ActionKind::Turn | ActionKind::Circle) {
            continue;
        }
        let want: f32 = match seg.action {
            // A circle is one whole turn, whatever its speed envelope integrates to.
            Action::Circle { side, .. } => side.sign() * std::f32::consts::TAU,
            _ => yaw_rate[seg.start..seg.end()].iter().sum(),
        };
        let got: f32 = out[seg.start..seg.end()].iter().sum();
        if got.abs() > 1e-6 {
            for v in &mut out[seg.start..seg.end()] {
                *v *= want / got;
            }
        }
    }
    out
}

/// Cubic ease 0→1.
pub fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::{Action, Side};

    #[test]
    fn a_circle_walk_turns_exactly_once_and_travels() {
        for side in [Side::Left, Side::Right] {
            let circle = Action::Circle {
                side,
                speed_mps: 1.0,
            };
            let program = Program::back_to_back(vec![circle], vec![90]);
            let traj = plan_trajectory(&program, Vec2::ZERO, 0.3);
            let turned = traj.heading[89] - traj.heading[0];
            assert!(
                (turned - side.sign() * std::f32::consts::TAU).abs() < 0.05,
                "{side:?}: {turned}"
            );
            let path: f32 = traj.xz.windows(2).map(|w| (w[1] - w[0]).length()).sum();
            assert!(path > 2.5, "{path}");
        }
    }
}
