//! Per-frame body parameters besides the legs: arm poses, head gaze, torso lean and the pelvis's
//! nominal height, built from the program.
//!
//! Two layers, so that captions have something left for the enhancement to add: the *action*
//! layer (waving, raising arms, squatting, jumping, looking around — what the caption states) and
//! a *style* layer drawn independently per segment (where the forearms are held, where the head
//! looks) that captions never mention. Held style values are cross-faded between segments by a
//! Gaussian; action layers carry their own ease-in/ease-out envelopes.

use rand::Rng;

use super::action::{Action, ArmStyles, Gait, Hands, Program, RaiseStyle, Side, Tempo};
use super::gait::jump_phases;
use super::trajectory::smoothstep;
use semboost_motion::skeleton::FPS;
use semboost_motion::smoothing::smooth_f32;

/// Cross-fade width (frames, σ) of held style values at segment boundaries (~0.5 s blends).
const STYLE_BLEND_SIGMA: f32 = 4.0;
/// Ease-in / ease-out time of arm actions (s).
const ARM_EASE_S: f32 = 0.45;

/// One arm's pose, radians: `flex` raises it forward, `abd` sideways, `twist` turns the upper arm
/// outward about its own axis, `elbow` bends the forearm.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmPose {
    pub flex: f32,
    pub abd: f32,
    pub twist: f32,
    pub elbow: f32,
}

impl ArmPose {
    pub const fn new(flex: f32, abd: f32, twist: f32, elbow: f32) -> Self {
        Self {
            flex,
            abd,
            twist,
            elbow,
        }
    }

    pub fn lerp(self, other: Self, w: f32) -> Self {
        let l = |a: f32, b: f32| a + (b - a) * w;
        Self::new(
            l(self.flex, other.flex),
            l(self.abd, other.abd),
            l(self.twist, other.twist),
            l(self.elbow, other.elbow),
        )
    }
}

/// Per-frame parameters (index 0 = left arm, 1 = right arm).
#[derive(Debug, Clone)]
pub struct BodyCurves {
    pub arms: [Vec<ArmPose>; 2],
    /// Head yaw relative to the chest (radians, + = to the person's left).
    pub head_yaw: Vec<f32>,
    /// Head pitch (radians, + = looking up).
    pub head_pitch: Vec<f32>,
    /// Forward lean of the torso (radians).
    pub lean: Vec<f32>,
    /// Nominal pelvis height (m) before the legs' reach lowers it.
    pub pelvis_height: Vec<f32>,
    /// Hips pushed back behind the root (m), for squats.
    pub pelvis_back: Vec<f32>,
    /// Arm swing per metre of fore-aft distance between the feet (radians per metre).
    pub swing_gain: Vec<f32>,
}

/// Draws a forearm/arm style nobody mentions: hanging, forearm forward, across the body, out to
/// the side, or hands up by the chest.
fn random_arm_style(rng: &mut impl Rng) -> ArmPose {
    let d = f32::to_radians;
    match rng.random_range(0..6) {
        0 | 1 => ArmPose::new(
            d(rng.random_range(-5.0..12.0)),
            d(rng.random_range(5.0..14.0)),
            d(rng.random_range(-15.0..15.0)),
            d(rng.random_range(5.0..30.0)),
        ),
        2 => ArmPose::new(
            d(rng.random_range(5.0..30.0)),
            d(rng.random_range(5.0..15.0)),
            d(rng.random_range(-10.0..15.0)),
            d(rng.random_range(75.0..105.0)),
        ),
        3 => ArmPose::new(
            d(rng.random_range(10.0..35.0)),
            d(rng.random_range(8.0..20.0)),
            d(rng.random_range(-75.0..-45.0)),
            d(rng.random_range(80.0..120.0)),
        ),
        4 => ArmPose::new(
            d(rng.random_range(0.0..20.0)),
            d(rng.random_range(15.0..35.0)),
            d(rng.random_range(45.0..80.0)),
            d(rng.random_range(70.0..100.0)),
        ),
        _ => ArmPose::new(
            d(rng.random_range(20.0..45.0)),
            d(rng.random_range(10.0..25.0)),
            d(rng.random_range(-20.0..10.0)),
            d(rng.random_range(115.0..140.0)),
        ),
    }
}

/// Share of segments that draw a [`wide_arm_pose`] under [`ArmStyles::Wide`].
const WIDE_SHARE: f64 = 0.5;

/// Draws an arm pose from the whole reachable range: raised forward from behind the body to
/// overhead, across the body to out to the side, the upper arm turned in or out, the elbow
/// straight to folded. Its forearm ends up in every direction the enhancer names.
fn wide_arm_pose(rng: &mut impl Rng) -> ArmPose {
    let d = f32::to_radians;
    ArmPose::new(
        d(rng.random_range(-45.0..150.0)),
        d(rng.random_range(-45.0..95.0)),
        d(rng.random_range(-90.0..90.0)),
        d(rng.random_range(0.0..130.0)),
    )
}

/// One arm's held pose for a segment, from `styles`.
fn arm_style(styles: ArmStyles, rng: &mut impl Rng) -> ArmPose {
    match styles {
        ArmStyles::Wide if rng.random_bool(WIDE_SHARE) => wide_arm_pose(rng),
        _ => random_arm_style(rng),
    }
}

/// Draws a gaze (yaw, pitch): straight ahead half the time, else well to one side and/or up/down.
fn random_gaze(rng: &mut impl Rng) -> (f32, f32) {
    if rng.random_bool(0.45) {
        return (
            rng.random_range(-8.0f32..8.0).to_radians(),
            rng.random_range(-6.0f32..6.0).to_radians(),
        );
    }
    let yaw = rng.random_range(40.0f32..75.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let yaw = if rng.random_bool(0.25) { 0.0 } else { yaw };
    let pitch = match rng.random_range(0..4) {
        0 => rng.random_range(22.0f32..35.0),
        1 => -rng.random_range(25.0f32..40.0),
        _ => rng.random_range(-6.0f32..6.0),
    };
    (yaw.to_radians(), pitch.to_radians())
}

/// Builds every curve; `stand_height` is the pelvis height with straight legs on flat feet.
pub fn body_curves(program: &Program, stand_height: f32, rng: &mut impl Rng) -> BodyCurves {
    let n = program.frames;
    let mut held_arms = [vec![ArmPose::default(); n], vec![ArmPose::default(); n]];
    let mut yaw = vec![0.0; n];
    let mut pitch = vec![0.0; n];
    let mut lean = vec![0.0; n];
    let mut height = vec![0.0; n];
    let mut gain = vec![0.0; n];
    for seg in &program.segments {
        let styles = [
            arm_style(program.arm_styles, rng),
            arm_style(program.arm_styles, rng),
        ];
        // Long segments may shift gaze halfway.
        let gazes = [random_gaze(rng), random_gaze(rng)];
        let shift = if seg.frames > 60 && rng.random_bool(0.4) {
            seg.start + seg.frames / 2
        } else {
            usize::MAX
        };
        let (seg_lean, seg_height, seg_gain, min_elbow) = posture(&seg.action, stand_height);
        for t in seg.start..seg.end() {
            for (arm, style) in held_arms.iter_mut().zip(styles) {
                arm[t] = ArmPose {
                    elbow: style.elbow.max(min_elbow),
                    ..style
                };
            }
            let g = gazes[usize::from(t >= shift)];
            yaw[t] = g.0;
            pitch[t] = g.1;
            lean[t] = seg_lean;
            height[t] = seg_height;
            gain[t] = seg_gain;
        }
    }
    let mut curves = BodyCurves {
        arms: held_arms.map(|a| smooth_arms(&a)),
        head_yaw: smooth_f32(&yaw, STYLE_BLEND_SIGMA),
        head_pitch: smooth_f32(&pitch, STYLE_BLEND_SIGMA),
        lean: smooth_f32(&lean, STYLE_BLEND_SIGMA),
        pelvis_height: smooth_f32(&height, 3.0),
        pelvis_back: vec![0.0; n],
        swing_gain: smooth_f32(&gain, 3.0),
    };
    let squat_arms_forward = rng.random_bool(0.5);
    for seg in &program.segments {
        apply_action(&mut curves, seg, program.tempo, squat_arms_forward);
    }
    curves
}

/// (lean radians, nominal pelvis height, arm swing gain, minimum elbow bend) of an action.
fn posture(action: &Action, stand: f32) -> (f32, f32, f32, f32) {
    match action {
        Action::Circle { .. } => (0.05, stand * 0.995, 0.9, 0.0),
        Action::Travel { gait, .. } => match gait {
            Gait::Walk => (0.05, stand * 0.995, 0.9, 0.0),
            Gait::Jog => (0.12, stand * 0.965, 1.1, 1.25),
            Gait::Run => (0.2, stand * 0.955, 1.3, 1.45),
        },
        Action::WalkBackwards { .. } => (0.0, stand * 0.985, 0.6, 0.0),
        Action::Sidestep { .. } => (0.03, stand * 0.97, 0.2, 0.0),
        Action::Turn { .. } => (0.03, stand * 0.975, 0.3, 0.0),
        _ => (0.02, stand * 0.975, 0.4, 0.0),
    }
}

fn smooth_arms(arms: &[ArmPose]) -> Vec<ArmPose> {
    let field = |f: fn(&ArmPose) -> f32| -> Vec<f32> {
        smooth_f32(&arms.iter().map(f).collect::<Vec<_>>(), STYLE_BLEND_SIGMA)
    };
    let (flex, abd, twist, elbow) = (
        field(|a| a.flex),
        field(|a| a.abd),
        field(|a| a.twist),
        field(|a| a.elbow),
    );
    (0..arms.len())
        .map(|t| ArmPose::new(flex[t], abd[t], twist[t], elbow[t]))
        .collect()
}

/// Ease-in / hold / ease-out weight of an action over its segment.
fn action_weight(u: usize, frames: usize, ease_s: f32) -> f32 {
    let ease = (ease_s * FPS).min(frames as f32 / 2.0);
    let a = smoothstep(u as f32 / ease);
    let b = smoothstep((frames - u) as f32 / ease);
    a.min(b)
}

/// 0→1→0 bump over `from..to` (sin²), 0 outside.
fn bump(t: usize, from: usize, to: usize) -> f32 {
    if t < from || t >= to {
        return 0.0;
    }
    let s = (t - from) as f32 / (to - from) as f32;
    (std::f32::consts::PI * s).sin().powi(2)
}

fn apply_action(
    c: &mut BodyCurves,
    seg: &super::action::Segment,
    tempo: Tempo,
    squat_arms_forward: bool,
) {
    let d = f32::to_radians;
    for u in 0..seg.frames {
        let t = seg.start + u;
        let s = u as f32 / seg.frames as f32;
        let w = action_weight(u, seg.frames, ARM_EASE_S);
        match &seg.action {
            Action::Wave { hands, hz } => {
                let osc = (std::f32::consts::TAU * hz * u as f32 / FPS).sin();
                let pose = ArmPose::new(d(5.0), d(105.0), d(90.0), d(75.0) + d(28.0) * osc);
                set_arms(c, t, *hands, pose, w);
            }
            Action::RaiseArms { hands, style } => {
                let pose = match style {
                    RaiseStyle::Overhead => ArmPose::new(d(168.0), d(12.0), d(0.0), d(8.0)),
                    RaiseStyle::Forward => ArmPose::new(d(88.0), d(6.0), d(0.0), d(6.0)),
                    RaiseStyle::Sideways => ArmPose::new(d(0.0), d(88.0), d(0.0), d(5.0)),
                };
                set_arms(c, t, *hands, pose, action_weight(u, seg.frames, 0.6));
            }
            Action::LookAround { sweeps } => {
                let sweep = (std::f32::consts::TAU * *sweeps as f32 * s).sin() * d(70.0);
                c.head_yaw[t] += (sweep - c.head_yaw[t]) * w;
                c.head_pitch[t] *= 1.0 - w;
            }
            Action::Squat { reps, depth_m } => {
                let rep_frames = seg.frames as f32 / *reps as f32;
                let local = u as f32 % rep_frames / rep_frames;
                let drop = depth_m * squat_profile(local);
                c.pelvis_height[t] -= drop;
                c.pelvis_back[t] = 0.45 * drop;
                c.lean[t] += 1.3 * drop;
                if squat_arms_forward {
                    let k = drop / depth_m;
                    let pose = ArmPose::new(d(80.0), d(8.0), d(0.0), d(10.0));
                    set_arms(c, t, Hands::Both, pose, k);
                }
            }
            Action::Kick { .. } => {
                c.lean[t] -= 0.12 * w;
                for arm in &mut c.arms {
                    arm[t].abd += d(20.0) * w;
                }
            }
            Action::Sit { drop_m, stand_up } => {
                let k = seat_profile(s, *stand_up);
                lower_pelvis(c, t, drop_m * k, SIT_BACK, SIT_LEAN);
                // Leaning forward to get the weight over the feet while going down or up.
                c.lean[t] += 0.35 * transition(s, *stand_up);
            }
            Action::StandUp { drop_m } => {
                let k = 1.0 - smoothstep((s - 0.25) / 0.5);
                lower_pelvis(c, t, drop_m * k, SIT_BACK, SIT_LEAN);
                c.lean[t] += 0.35 * bump(u, seg.frames / 4, seg.frames * 3 / 4);
            }
            Action::Crouch { depth_m, stand_up } => {
                let k = seat_profile(s, *stand_up);
                lower_pelvis(c, t, depth_m * k, CROUCH_BACK, CROUCH_LEAN);
                if squat_arms_forward {
                    let pose = ArmPose::new(d(60.0), d(10.0), d(0.0), d(35.0));
                    set_arms(c, t, Hands::Both, pose, k);
                }
            }
            Action::Jump { .. } => {}
            _ => {}
        }
    }
    if let Action::Jump { reps, height_m, .. } = &seg.action {
        for rep in 0..*reps {
            let p = jump_phases(seg, *reps, rep, *height_m, tempo);
            for t in p.crouch..p.recovered.min(c.lean.len()) {
                let crouch = bump(t, p.crouch, p.takeoff + 1) * 0.17;
                let absorb = bump(t, p.landing.saturating_sub(1), p.recovered) * 0.13;
                let flight = if (p.takeoff..p.landing).contains(&t) {
                    let s = (t - p.takeoff) as f32 / (p.landing - p.takeoff) as f32;
                    4.0 * height_m * s * (1.0 - s) + 0.03
                } else {
                    0.0
                };
                c.pelvis_height[t] += flight - crouch - absorb;
                c.lean[t] += 2.0 * (crouch + absorb);
                let back = ArmPose::new(d(-40.0), d(10.0), d(0.0), d(15.0));
                let up = ArmPose::new(d(110.0), d(15.0), d(0.0), d(20.0));
                let swing_back = bump(t, p.crouch, p.takeoff + 1);
                let swing_up = bump(t, p.takeoff.saturating_sub(1), p.recovered);
                set_arms(c, t, Hands::Both, back, swing_back * 0.8);
                set_arms(c, t, Hands::Both, up, swing_up * 0.8);
            }
        }
    }
}

/// Hips pushed back per metre of pelvis drop when sitting (onto a seat behind the feet).
const SIT_BACK: f32 = 0.6;
/// Torso lean (radians) per metre of drop when seated: nearly upright.
const SIT_LEAN: f32 = 0.3;
/// Hips back per metre of drop in a crouch: the weight stays over the feet.
const CROUCH_BACK: f32 = 0.4;
/// Torso lean per metre of drop in a crouch (folded forward, like a deep squat).
const CROUCH_LEAN: f32 = 1.4;

/// Lowers the pelvis by `drop` m, pushing the hips back and leaning the torso in proportion.
fn lower_pelvis(c: &mut BodyCurves, t: usize, drop: f32, back: f32, lean: f32) {
    c.pelvis_height[t] -= drop;
    c.pelvis_back[t] = c.pelvis_back[t].max(back * drop);
    c.lean[t] += lean * drop;
}

/// How far down (0..1) a sit or crouch is at `s` of its segment: down in the first 30 %, held,
/// and — with `stand_up` — back up over the last 30 %.
fn seat_profile(s: f32, stand_up: bool) -> f32 {
    let down = smoothstep(s / 0.3);
    if stand_up {
        down.min(smoothstep((1.0 - s) / 0.3))
    } else {
        down
    }
}

/// 0→1→0 over each going-down / getting-up phase of [`seat_profile`].
fn transition(s: f32, stand_up: bool) -> f32 {
    let phase = |x: f32| (std::f32::consts::PI * x.clamp(0.0, 1.0)).sin();
    let down = if s < 0.3 { phase(s / 0.3) } else { 0.0 };
    let up = if stand_up && s > 0.7 {
        phase((s - 0.7) / 0.3)
    } else {
        0.0
    };
    down.max(up)
}

/// Squat depth over one repetition: down, brief hold, up.
fn squat_profile(s: f32) -> f32 {
    let x = if s < 0.45 {
        smoothstep(s / 0.45)
    } else if s < 0.55 {
        1.0
    } else {
        smoothstep((1.0 - s) / 0.45)
    };
    x.min(1.0)
}

fn set_arms(c: &mut BodyCurves, t: usize, hands: Hands, pose: ArmPose, w: f32) {
    for (side, arm) in [Side::Left, Side::Right].into_iter().zip(c.arms.iter_mut()) {
        if hands.uses(side) {
            arm[t] = arm[t].lerp(pose, w);
        }
    }
}
