//! Footstep planning: when each foot lifts off and where it lands, so that a stance foot stays
//! exactly where it was planted (no sliding) while the root follows its trajectory.
//!
//! Stepping actions advance a gait phase at their cadence; each half cycle one foot swings for
//! `swing_fraction` of a cycle and lands under its hip as it will be at mid-stance (the classic
//! procedural-locomotion placement rule). When stepping stops, a foot left out of place takes one
//! closing step. Jumps lift both feet together and kicks swing one foot out and back.

use glam::{Quat, Vec2, Vec3};

use super::action::{Action, Program, Segment, Side, Tempo, JUMP_BEAT_S};
use super::trajectory::Trajectory;
use semboost_motion::skeleton::FPS;

/// Height of the ankle joint above the floor when the foot is planted flat (m); the toe joint
/// then touches the floor (HumanML3D ankles sit 6–9 cm above their toes).
pub const ANKLE_HEIGHT: f32 = 0.065;
/// Foot-bone pitch (radians) that puts the toe [`ANKLE_HEIGHT`] below the ankle.
pub fn rest_foot_pitch(foot_len: f32) -> f32 {
    (ANKLE_HEIGHT / foot_len).clamp(-1.0, 1.0).asin()
}
/// Toe-out of each foot relative to the body heading (radians, ~7°, typical standing posture).
const TOE_OUT: f32 = 0.12;
/// A foot further than this (m) from its home when stepping stops takes a closing step.
const CLOSING_STEP_MIN_DIST: f32 = 0.05;
/// ... or turned further than this (radians) from the body heading.
const CLOSING_STEP_MIN_YAW: f32 = 0.2;
/// Duration of a closing step (frames, 0.35 s).
const CLOSING_STEP_FRAMES: usize = 7;
/// Frames before lift-off during which the heel peels off (the foot pivots about the toe).
const HEEL_OFF_FRAMES: usize = 4;

/// Where a planted foot is: the ankle's floor position and the foot's yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPlant {
    pub ankle_xz: Vec2,
    pub yaw: f32,
}

/// What a step does between lift-off and touch-down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepKind {
    /// A walking or running step with this swing height (m).
    Walk { height: f32, heel_off: f32 },
    /// Both feet leave the floor together; the foot follows a ballistic arc of this apex (m).
    Jump { height: f32 },
    /// The foot swings forward and up to `height` (m) above the floor, `reach` (m) ahead.
    Kick { height: f32, reach: f32 },
}

/// One swing of one foot, frames `start..=end` (planted at `start` and again at `end`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub start: usize,
    pub end: usize,
    pub from: FootPlant,
    pub to: FootPlant,
    pub kind: StepKind,
}

/// Steps of both feet (index 0 = left, 1 = right), each list in time order.
#[derive(Debug, Clone)]
pub struct FootPlan {
    pub steps: [Vec<Step>; 2],
    pub initial: [FootPlant; 2],
    /// Half the distance between the feet's lines (m).
    pub half_width: f32,
}

/// Where the ankle of `foot` stands when the person is at rest at frame `t`.
pub fn home(traj: &Trajectory, t: usize, foot: usize, half_width: f32) -> FootPlant {
    let t = t.min(traj.xz.len() - 1);
    let side = if foot == 0 { 1.0 } else { -1.0 };
    FootPlant {
        ankle_xz: traj.body_point(t, -side * half_width, -0.03),
        yaw: traj.heading[t] + side * TOE_OUT,
    }
}

/// Plans every step of the program.
pub fn plan_steps(program: &Program, traj: &Trajectory, half_width: f32) -> FootPlan {
    let initial = [home(traj, 0, 0, half_width), home(traj, 0, 1, half_width)];
    let mut plan = FootPlan {
        steps: [Vec::new(), Vec::new()],
        initial,
        half_width,
    };
    let segs = &program.segments;
    let mut i = 0;
    while i < segs.len() {
        if segs[i].action.kind().is_stepping() {
            // A run of consecutive stepping segments shares one gait phase.
            let mut j = i;
            while j + 1 < segs.len() && segs[j + 1].action.kind().is_stepping() {
                j += 1;
            }
            let end = segs[j].end();
            plan_stepping(program, traj, &mut plan, segs[i].start, end);
            close_steps(traj, &mut plan, end.min(program.frames - 1), program.frames);
            i = j + 1;
        } else {
            plan_special(program, traj, &mut plan, i);
            i += 1;
        }
    }
    plan
}

/// A planted foot this far (m) behind or ahead of where it would stand under the hip lifts off at
/// once: it keeps stance legs in reach when the speed changes faster than the cadence (e.g. a
/// walk breaking into a run). Steady running stays about at it (±0.35 m per stance).
const REACTIVE_STEP_DIST: f32 = 0.38;

/// Whether `foot` is in the air at frame `t`.
fn swinging(plan: &FootPlan, foot: usize, t: usize) -> bool {
    plan.steps[foot].last().is_some_and(|s| s.end > t)
}

/// Phase-driven stepping over frames `from..to`, with reactive steps for feet left behind.
fn plan_stepping(
    program: &Program,
    traj: &Trajectory,
    plan: &mut FootPlan,
    from: usize,
    to: usize,
) {
    let first = program.segment_at(from);
    // The foot on the side the body moves or turns towards leads.
    let mut foot = match &program.segments[first].action {
        Action::Sidestep { side, .. } | Action::Turn { side, .. } => side_foot(*side),
        _ if program.tempo == Tempo::Locked => 0,
        _ => (traj.heading.len() + from) % 2,
    };
    let mut phase = 0.6f32;
    for t in from..to {
        let (cadence, swing_fraction) = gait_timing(program, traj, t);
        phase += cadence / FPS;
        let mut due = None;
        if phase >= 1.0 {
            phase -= 1.0;
            due = Some(foot);
        }
        let behind = |f: usize| {
            (home(traj, t, f, plan.half_width).ankle_xz - last_plant(plan, f).ankle_xz).length()
        };
        if let Some(f) = (0..2)
            .filter(|&f| !swinging(plan, f, t) && behind(f) > REACTIVE_STEP_DIST)
            .max_by(|&a, &b| behind(a).total_cmp(&behind(b)))
        {
            due = Some(f);
        }
        let Some(mut f) = due else { continue };
        if swinging(plan, f, t) {
            f = 1 - f;
            if swinging(plan, f, t) {
                continue;
            }
        }
        foot = 1 - f;
        let cycle_frames = 2.0 / cadence * FPS;
        let swing = (swing_fraction * cycle_frames).round().max(3.0) as usize;
        let start = t;
        let end = start + swing;
        // Land under the hip as it will be at mid-stance, timed by the gait at touch-down.
        let (landing_cadence, landing_swing) = gait_timing(program, traj, end.min(to - 1));
        let stance = 2.0 / landing_cadence * FPS * (1.0 - landing_swing);
        let action = &program.segments[program.segment_at(t)].action;
        let target_t = ((end as f32 + stance / 2.0) as usize).min(to);
        let from_plant = last_plant(plan, f);
        let to_plant = home(traj, target_t, f, plan.half_width);
        let dist = (to_plant.ankle_xz - from_plant.ankle_xz).length();
        if dist < 0.01 && angle_diff(to_plant.yaw, from_plant.yaw).abs() < 0.02 {
            // Nothing to do (e.g. the last moments of a stop): keep the foot down.
            continue;
        }
        let height = swing_height(action, dist);
        plan.steps[f].push(Step {
            start,
            end,
            from: from_plant,
            to: to_plant,
            kind: StepKind::Walk {
                height,
                heel_off: (dist * 1.1).min(0.6),
            },
        });
    }
}

/// Longest step (m) before the cadence has to rise: while a fast gait slows down into a slower
/// one, the feet keep the quicker rhythm until the body's speed allows the new one.
const MAX_STEP_LENGTH: f32 = 1.1;
/// Swing fraction while the cadence is set by speed rather than by the action (a jog's).
const SPEED_LED_SWING_FRACTION: f32 = 0.6;

/// (steps per second, swing fraction) at frame `t`: the action's, or faster while the root moves
/// too fast for it.
fn gait_timing(program: &Program, traj: &Trajectory, t: usize) -> (f32, f32) {
    let action = &program.segments[program.segment_at(t)].action;
    let next = (t + 1).min(traj.xz.len() - 1);
    let speed = (traj.xz[next] - traj.xz[t]).length() * FPS;
    let needed = speed / MAX_STEP_LENGTH;
    let cadence = program.cadence(action);
    if needed > cadence {
        (
            needed,
            SPEED_LED_SWING_FRACTION.max(action.swing_fraction()),
        )
    } else {
        (cadence.max(0.5), action.swing_fraction())
    }
}

/// Swing apex above the floor for a stepping action (m).
fn swing_height(action: &Action, dist: f32) -> f32 {
    let base = match action {
        Action::Circle { .. } => 0.07,
        Action::Travel { gait, .. } => match gait {
            super::action::Gait::Walk => 0.07,
            super::action::Gait::Jog => 0.14,
            super::action::Gait::Run => 0.2,
        },
        _ => 0.06,
    };
    base * (0.5 + dist).min(1.2)
}

/// After stepping stops at frame `at`, moves any foot still out of place under its hip.
fn close_steps(traj: &Trajectory, plan: &mut FootPlan, at: usize, frames: usize) {
    for foot in 0..2 {
        let current = last_plant(plan, foot);
        let target = home(traj, at, foot, plan.half_width);
        let off = (current.ankle_xz - target.ankle_xz).length();
        let yaw_off = angle_diff(current.yaw, target.yaw).abs();
        if off < CLOSING_STEP_MIN_DIST && yaw_off < CLOSING_STEP_MIN_YAW {
            continue;
        }
        let start = at.max(last_end(plan, foot, 0) + 1) + foot * 3;
        if start + 2 >= frames {
            continue;
        }
        plan.steps[foot].push(Step {
            start,
            end: start + CLOSING_STEP_FRAMES,
            from: current,
            to: target,
            kind: StepKind::Walk {
                height: 0.05,
                heel_off: 0.2,
            },
        });
    }
}

/// Steps of jumps and kicks inside segment `i`.
fn plan_special(program: &Program, traj: &Trajectory, plan: &mut FootPlan, i: usize) {
    let seg = &program.segments[i];
    match &seg.action {
        Action::Jump { reps, height_m, .. } => {
            for rep in 0..*reps {
                let phases = jump_phases(seg, *reps, rep, *height_m, program.tempo);
                for foot in 0..2 {
                    let from = last_plant(plan, foot);
                    if phases.takeoff <= last_end(plan, foot, 0) {
                        continue;
                    }
                    let to = home(traj, phases.landing, foot, plan.half_width);
                    plan.steps[foot].push(Step {
                        start: phases.takeoff,
                        end: phases.landing,
                        from,
                        to,
                        kind: StepKind::Jump { height: *height_m },
                    });
                }
            }
        }
        Action::Kick {
            side,
            reps,
            height_m,
        } => {
            let foot = side_foot(*side);
            for rep in 0..*reps {
                let (start, end) = kick_window(seg.start, seg.frames, *reps, rep);
                if start <= last_end(plan, foot, 0) + 1 {
                    continue;
                }
                let from = last_plant(plan, foot);
                plan.steps[foot].push(Step {
                    start,
                    end,
                    from,
                    to: from,
                    kind: StepKind::Kick {
                        height: *height_m,
                        reach: 0.25 + 0.5 * height_m,
                    },
                });
            }
        }
        _ => {}
    }
}

/// Key frames of one jump repetition.
#[derive(Debug, Clone, Copy)]
pub struct JumpPhases {
    /// Knees start to bend.
    pub crouch: usize,
    pub takeoff: usize,
    pub landing: usize,
    /// Standing tall again.
    pub recovered: usize,
}

/// Crouch → take-off → flight (ballistic, `height` apex) → landing → recovery of rep `rep` of
/// the jump segment `seg`: the reps share the segment ([`Tempo::Free`]) or follow each other
/// every [`JUMP_BEAT_S`] at most ([`Tempo::Locked`]; a short segment still fits them all).
pub fn jump_phases(seg: &Segment, reps: u32, rep: u32, height: f32, tempo: Tempo) -> JumpPhases {
    const GRAVITY: f32 = 9.81;
    let (start, frames) = (seg.start, seg.frames);
    let lead = (0.3 * FPS) as usize;
    let spread = (frames.saturating_sub(lead) / reps as usize).max(10);
    let rep_frames = match tempo {
        Tempo::Free => spread,
        Tempo::Locked => spread.min((JUMP_BEAT_S * FPS) as usize),
    };
    let s = start + lead + rep as usize * rep_frames;
    let flight = ((2.0 * (2.0 * height / GRAVITY).sqrt()) * FPS)
        .round()
        .max(4.0) as usize;
    let crouch_frames = ((rep_frames - flight) as f32 * 0.45) as usize;
    JumpPhases {
        crouch: s,
        takeoff: s + crouch_frames,
        landing: s + crouch_frames + flight,
        recovered: (s + rep_frames).min(start + frames),
    }
}

/// Lift-off and touch-down of kick `rep`.
pub fn kick_window(start: usize, frames: usize, reps: u32, rep: u32) -> (usize, usize) {
    let lead = (0.35 * FPS) as usize;
    let rep_frames = frames.saturating_sub(lead) / reps as usize;
    let s = start + lead + rep as usize * rep_frames;
    (s, s + (rep_frames as f32 * 0.8) as usize)
}

fn side_foot(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

fn last_plant(plan: &FootPlan, foot: usize) -> FootPlant {
    plan.steps[foot].last().map_or(plan.initial[foot], |s| s.to)
}

fn last_end(plan: &FootPlan, foot: usize, default: usize) -> usize {
    plan.steps[foot].last().map_or(default, |s| s.end)
}

/// `a − b` wrapped into −π..π.
pub fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    if d > std::f32::consts::PI {
        d - std::f32::consts::TAU
    } else {
        d
    }
}

/// Target pose of one foot at one frame.
#[derive(Debug, Clone, Copy)]
pub struct FootTarget {
    /// World position the ankle should reach.
    pub ankle: Vec3,
    /// World rotation of the ankle joint (orients the foot bone).
    pub rotation: Quat,
    /// Whether the foot is planted (toe fixed on the floor).
    pub planted: bool,
}

/// The foot's target at frame `t` given its steps; `foot_len` is the ankle→toe bone length.
pub fn foot_target(plan: &FootPlan, foot: usize, t: usize, foot_len: f32) -> FootTarget {
    let steps = &plan.steps[foot];
    let pitch0 = rest_foot_pitch(foot_len);
    let idx = steps.partition_point(|s| s.end <= t);
    let planted_at = if idx == 0 {
        plan.initial[foot]
    } else {
        steps[idx - 1].to
    };
    if let Some(step) = steps.get(idx).filter(|s| s.start < t) {
        return swing_target(step, t, pitch0, foot_len);
    }
    // Planted; the heel peels off just before a walking lift-off (pivot about the toe).
    let mut heel = 0.0;
    if let Some(next) = steps.get(idx) {
        if let StepKind::Walk { heel_off, .. } = next.kind {
            let lead = next.start.saturating_sub(t);
            if lead < HEEL_OFF_FRAMES {
                let x = 1.0 - lead as f32 / HEEL_OFF_FRAMES as f32;
                heel = heel_off * x * x;
            }
        }
    }
    planted_target(planted_at, pitch0, heel, foot_len)
}

/// Ankle rotation of a foot with yaw `yaw` pitched toe-down by `pitch`.
fn foot_rotation(yaw: f32, pitch: f32) -> Quat {
    Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch)
}

/// Flat-planted foot, heel raised by `heel` radians about the toe.
fn planted_target(plant: FootPlant, pitch0: f32, heel: f32, foot_len: f32) -> FootTarget {
    let flat = foot_rotation(plant.yaw, pitch0);
    let toe = Vec3::new(plant.ankle_xz.x, ANKLE_HEIGHT, plant.ankle_xz.y)
        + flat * Vec3::new(0.0, 0.0, foot_len);
    let rotation = foot_rotation(plant.yaw, pitch0 + heel);
    FootTarget {
        ankle: toe - rotation * Vec3::new(0.0, 0.0, foot_len),
        rotation,
        planted: true,
    }
}

fn swing_target(step: &Step, t: usize, pitch0: f32, foot_len: f32) -> FootTarget {
    let s = (t - step.start) as f32 / (step.end - step.start) as f32;
    let e = s * s * (3.0 - 2.0 * s);
    let from = step.from.ankle_xz;
    let to = step.to.ankle_xz;
    let yaw = step.from.yaw + angle_diff(step.to.yaw, step.from.yaw) * e;
    let bump = (std::f32::consts::PI * s).sin();
    let (xz, lift, pitch) = match step.kind {
        StepKind::Walk { height, heel_off } => {
            let start = planted_target(step.from, pitch0, heel_off, foot_len).ankle;
            let lift_off = start.y - ANKLE_HEIGHT;
            // Toe lifts first (heel-off pitch fades), then the foot flattens for the landing.
            let pitch = pitch0 + heel_off * (1.0 - e) * (1.0 - s) - 0.25 * bump * s;
            let start_xz = Vec2::new(start.x, start.z);
            (
                start_xz.lerp(to, e),
                height * bump + lift_off * (1.0 - e),
                pitch,
            )
        }
        StepKind::Jump { height } => {
            let ballistic = 4.0 * height * s * (1.0 - s);
            (
                from.lerp(to, s),
                ballistic + 0.08 * bump,
                pitch0 + 0.35 * bump,
            )
        }
        StepKind::Kick { height, reach } => {
            let fwd = Vec2::new(step.from.yaw.sin(), step.from.yaw.cos());
            let out = bump.powf(1.5);
            let xz =
                from + fwd * (reach * out - 0.12 * (2.0 * std::f32::consts::PI * s).sin().max(0.0));
            (xz, height * out * out.sqrt(), pitch0 + 0.6 * out)
        }
    };
    let rotation = foot_rotation(yaw, pitch);
    // Keep the toe off the floor while swinging.
    let toe_drop = (rotation * Vec3::new(0.0, 0.0, foot_len)).y;
    let y = (ANKLE_HEIGHT + lift).max(-toe_drop + 0.005);
    FootTarget {
        ankle: Vec3::new(xz.x, y, xz.y),
        rotation,
        planted: false,
    }
}
