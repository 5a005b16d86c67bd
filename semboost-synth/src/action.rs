//! The action grammar of the procedural dataset: what a clip does, segment by segment, with the
//! parameters that its captions mention (speed words, sides, turn angles, repetitions) and the
//! numeric ones they do not (metres per second, cadence, heights).
//!
//! A [`Program`] is 1–3 [`Segment`]s played one after another ("walks forward, then turns left and
//! waves"); [`sample_program`] draws one with a total length of 40..=199 frames at 20 fps.

use rand::Rng;
use serde::Serialize;

use semboost_motion::skeleton::FPS;

/// Shortest clip the generator makes (HumanML3D's training filter keeps 40 ≤ frames < 200).
pub const MIN_FRAMES: usize = 40;
/// Longest clip the generator makes.
pub const MAX_FRAMES: usize = 199;

/// The kinds of action, the unit the caption test checks against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    Walk,
    Jog,
    Run,
    Sidestep,
    WalkBackwards,
    Turn,
    Jump,
    Squat,
    Wave,
    RaiseArms,
    Kick,
    Idle,
    LookAround,
    /// Sits down (on a chair the scene does not show): the pelvis lowers to seat height.
    Sit,
    /// Rises from sitting to standing.
    StandUp,
    /// Goes down into a low crouch and holds it.
    Crouch,
    /// Walks a full circle.
    Circle,
}

impl ActionKind {
    /// Every kind, in declaration order.
    pub const ALL: [ActionKind; 17] = [
        ActionKind::Walk,
        ActionKind::Jog,
        ActionKind::Run,
        ActionKind::Sidestep,
        ActionKind::WalkBackwards,
        ActionKind::Turn,
        ActionKind::Jump,
        ActionKind::Squat,
        ActionKind::Wave,
        ActionKind::RaiseArms,
        ActionKind::Kick,
        ActionKind::Idle,
        ActionKind::LookAround,
        ActionKind::Sit,
        ActionKind::StandUp,
        ActionKind::Crouch,
        ActionKind::Circle,
    ];

    /// Whether the feet keep stepping (the gait planner drives them).
    pub fn is_stepping(self) -> bool {
        matches!(
            self,
            ActionKind::Walk
                | ActionKind::Jog
                | ActionKind::Run
                | ActionKind::Sidestep
                | ActionKind::WalkBackwards
                | ActionKind::Turn
                | ActionKind::Circle
        )
    }

    /// Whether the root travels.
    pub fn is_travelling(self) -> bool {
        self.is_stepping() && self != ActionKind::Turn
    }

    /// Snake-case name (as in the statistics summary).
    pub fn name(self) -> &'static str {
        match self {
            ActionKind::Walk => "walk",
            ActionKind::Jog => "jog",
            ActionKind::Run => "run",
            ActionKind::Sidestep => "sidestep",
            ActionKind::WalkBackwards => "walk_backwards",
            ActionKind::Turn => "turn",
            ActionKind::Jump => "jump",
            ActionKind::Squat => "squat",
            ActionKind::Wave => "wave",
            ActionKind::RaiseArms => "raise_arms",
            ActionKind::Kick => "kick",
            ActionKind::Idle => "idle",
            ActionKind::LookAround => "look_around",
            ActionKind::Sit => "sit",
            ActionKind::StandUp => "stand_up",
            ActionKind::Crouch => "crouch",
            ActionKind::Circle => "circle",
        }
    }
}

/// Left or right, relative to the person.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// +1 for left (turning left is a positive yaw about +Y), −1 for right.
    pub fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    pub fn word(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    fn random<R: Rng + ?Sized>(rng: &mut R) -> Self {
        if rng.random_bool(0.5) {
            Side::Left
        } else {
            Side::Right
        }
    }
}

/// Which hand(s) an arm action uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hands {
    One(Side),
    Both,
}

impl Hands {
    /// Whether the arm on `side` takes part.
    pub fn uses(self, side: Side) -> bool {
        match self {
            Hands::One(s) => s == side,
            Hands::Both => true,
        }
    }

    fn random<R: Rng + ?Sized>(rng: &mut R) -> Self {
        if rng.random_bool(0.3) {
            Hands::Both
        } else {
            Hands::One(Side::random(rng))
        }
    }
}

/// The speed word a caption may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pace {
    Slow,
    Normal,
    Fast,
}

impl Pace {
    fn random<R: Rng + ?Sized>(rng: &mut R) -> Self {
        match rng.random_range(0..4) {
            0 => Pace::Slow,
            3 => Pace::Fast,
            _ => Pace::Normal,
        }
    }

    /// Position 0..1 inside a gait's speed range.
    fn fraction<R: Rng + ?Sized>(self, rng: &mut R) -> f32 {
        match self {
            Pace::Slow => rng.random_range(0.0..0.3),
            Pace::Normal => rng.random_range(0.3..0.7),
            Pace::Fast => rng.random_range(0.7..1.0),
        }
    }
}

/// How raised arms are held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RaiseStyle {
    Overhead,
    Forward,
    Sideways,
}

/// Gaits of travelling segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Gait {
    Walk,
    Jog,
    Run,
}

/// One action with every parameter the motion needs.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Action {
    /// Walk, jog or run forward, possibly curving (`curve_deg` > 0 bends to the left).
    Travel {
        gait: Gait,
        pace: Pace,
        speed_mps: f32,
        curve_deg: f32,
    },
    Sidestep {
        side: Side,
        speed_mps: f32,
    },
    WalkBackwards {
        pace: Pace,
        speed_mps: f32,
    },
    Turn {
        side: Side,
        degrees: f32,
    },
    Jump {
        reps: u32,
        forward_m: f32,
        height_m: f32,
    },
    Squat {
        reps: u32,
        depth_m: f32,
    },
    Wave {
        hands: Hands,
        hz: f32,
    },
    RaiseArms {
        hands: Hands,
        style: RaiseStyle,
    },
    Kick {
        side: Side,
        reps: u32,
        height_m: f32,
    },
    Idle,
    LookAround {
        sweeps: u32,
    },
    /// Lowers the pelvis by `drop_m` onto a seat; `stand_up` rises again before the end.
    Sit {
        drop_m: f32,
        stand_up: bool,
    },
    /// Starts seated (pelvis `drop_m` below standing) and stands up.
    StandUp {
        drop_m: f32,
    },
    /// A deep crouch (`depth_m` pelvis drop) held; `stand_up` rises again before the end.
    Crouch {
        depth_m: f32,
        stand_up: bool,
    },
    /// Walks one full circle, turning towards `side`.
    Circle {
        side: Side,
        speed_mps: f32,
    },
}

impl Action {
    pub fn kind(&self) -> ActionKind {
        match self {
            Action::Travel { gait, .. } => match gait {
                Gait::Walk => ActionKind::Walk,
                Gait::Jog => ActionKind::Jog,
                Gait::Run => ActionKind::Run,
            },
            Action::Sidestep { .. } => ActionKind::Sidestep,
            Action::WalkBackwards { .. } => ActionKind::WalkBackwards,
            Action::Turn { .. } => ActionKind::Turn,
            Action::Jump { .. } => ActionKind::Jump,
            Action::Squat { .. } => ActionKind::Squat,
            Action::Wave { .. } => ActionKind::Wave,
            Action::RaiseArms { .. } => ActionKind::RaiseArms,
            Action::Kick { .. } => ActionKind::Kick,
            Action::Idle => ActionKind::Idle,
            Action::LookAround { .. } => ActionKind::LookAround,
            Action::Sit { .. } => ActionKind::Sit,
            Action::StandUp { .. } => ActionKind::StandUp,
            Action::Crouch { .. } => ActionKind::Crouch,
            Action::Circle { .. } => ActionKind::Circle,
        }
    }

    /// Cadence in steps per second for stepping actions (0 otherwise).
    pub fn cadence(&self) -> f32 {
        match self {
            Action::Travel {
                gait, speed_mps, ..
            } => match gait {
                Gait::Walk => walk_cadence(*speed_mps),
                Gait::Jog => 2.45 + 0.1 * speed_mps,
                Gait::Run => 2.7 + 0.1 * speed_mps,
            },
            Action::Sidestep { .. } => 1.7,
            Action::WalkBackwards { .. } => 1.8,
            Action::Turn { .. } => 1.9,
            Action::Circle { speed_mps, .. } => walk_cadence(*speed_mps),
            _ => 0.0,
        }
    }

    /// Fraction of a gait cycle each foot spends in the air.
    pub fn swing_fraction(&self) -> f32 {
        match self {
            Action::Travel {
                gait: Gait::Jog, ..
            } => 0.62,
            Action::Travel {
                gait: Gait::Run, ..
            } => 0.7,
            _ => 0.4,
        }
    }
}

/// Steps per second of a walk at `speed_mps`.
fn walk_cadence(speed_mps: f32) -> f32 {
    1.5 + 0.35 * speed_mps
}

/// One action and where it sits in the clip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    pub action: Action,
    /// First frame.
    pub start: usize,
    /// Number of frames.
    pub frames: usize,
}

impl Segment {
    pub fn end(&self) -> usize {
        self.start + self.frames
    }
}

/// The whole clip: segments back to back, covering `0..frames`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Program {
    pub segments: Vec<Segment>,
    pub frames: usize,
    /// How repeated movements are timed (not part of the written program: the captions and
    /// segments say what happens, the tempo only when).
    #[serde(skip)]
    pub tempo: Tempo,
    /// Which unmentioned arm poses the clip's segments hold (like the tempo, not written).
    #[serde(skip)]
    pub arm_styles: ArmStyles,
}

/// The distribution of the arm poses a clip holds without its caption saying so (the style layer
/// of [`crate::body`]), which Semantic Enhancement then describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ArmStyles {
    /// Hanging, forearm forward, across the body, out to the side, or hands up by the chest (the
    /// full, demo and everyday mixes): the left forearm is mostly "left front" or "left".
    #[default]
    Classic,
    /// Half the segments draw a pose from the whole reachable range instead (the compass mix,
    /// issue #37), so that the left forearm takes every status the enhancer names — front,
    /// across the body to the right, behind, raised — not only the few a relaxed arm takes.
    Wide,
}

/// How a clip times its repeated movements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tempo {
    /// Jumps spread over their segment, a walk's cadence set by its speed, the lead foot by the
    /// clip's length (the full and demo mixes).
    #[default]
    Free,
    /// One rhythm for every clip (the everyday mix): a jump every [`JUMP_BEAT_S`] from its
    /// segment's start, walks at [`LOCKED_WALK_CADENCE`] starting on the left foot. Clips of one
    /// action then agree frame by frame, so a small model learns the rhythm itself instead of
    /// averaging many phases into a shuffle and a hover (issue #22: its jumps did not leave the
    /// floor and its walking feet slid).
    Locked,
}

/// Slowest and fastest forward walk (m/s).
pub const WALK_SPEED_MPS: (f32, f32) = (0.7, 1.45);
/// Slowest and fastest jog (m/s).
pub const JOG_SPEED_MPS: (f32, f32) = (1.8, 2.6);
/// Slowest and fastest run (m/s).
pub const RUN_SPEED_MPS: (f32, f32) = (2.8, 3.8);
/// Seconds from one jump's crouch to the next under [`Tempo::Locked`].
pub const JUMP_BEAT_S: f32 = 1.3;
/// Steps per second of every forward walk and circle under [`Tempo::Locked`].
pub const LOCKED_WALK_CADENCE: f32 = 1.9;

impl Program {
    /// `actions` played one after another, action i lasting `frames[i]` frames.
    pub fn back_to_back(actions: Vec<Action>, frames: Vec<usize>) -> Self {
        let mut start = 0;
        let segments = actions
            .into_iter()
            .zip(frames)
            .map(|(action, n)| {
                let seg = Segment {
                    action,
                    start,
                    frames: n,
                };
                start += n;
                seg
            })
            .collect();
        Program {
            segments,
            frames: start,
            tempo: Tempo::Free,
            arm_styles: ArmStyles::Classic,
        }
    }

    /// The same program timed by `tempo`.
    pub fn with_tempo(self, tempo: Tempo) -> Self {
        Program { tempo, ..self }
    }

    /// The same program holding arm poses drawn from `arm_styles`.
    pub fn with_arm_styles(self, arm_styles: ArmStyles) -> Self {
        Program { arm_styles, ..self }
    }

    /// Steps per second of `action` in this program's tempo (0 for non-stepping actions).
    pub fn cadence(&self, action: &Action) -> f32 {
        match (self.tempo, action) {
            (
                Tempo::Locked,
                Action::Travel {
                    gait: Gait::Walk, ..
                }
                | Action::Circle { .. },
            ) => LOCKED_WALK_CADENCE,
            _ => action.cadence(),
        }
    }

    /// The action kinds in playing order.
    pub fn kinds(&self) -> Vec<ActionKind> {
        self.segments.iter().map(|s| s.action.kind()).collect()
    }

    /// The segment playing at frame `t` (the last one past the end).
    pub fn segment_at(&self, t: usize) -> usize {
        self.segments
            .iter()
            .position(|s| t < s.end())
            .unwrap_or(self.segments.len() - 1)
    }
}

/// Action weights of the full mix: locomotion is the bulk of HumanML3D; every kind of issue #4
/// still appears often.
const FULL_MIX_WEIGHTS: [(ActionKind, u32); 13] = [
    (ActionKind::Walk, 16),
    (ActionKind::Jog, 7),
    (ActionKind::Run, 6),
    (ActionKind::Sidestep, 5),
    (ActionKind::WalkBackwards, 5),
    (ActionKind::Turn, 9),
    (ActionKind::Jump, 7),
    (ActionKind::Squat, 6),
    (ActionKind::Wave, 8),
    (ActionKind::RaiseArms, 8),
    (ActionKind::Kick, 6),
    (ActionKind::Idle, 4),
    (ActionKind::LookAround, 5),
];

/// Draws one action.
fn sample_action(rng: &mut impl Rng) -> Action {
    action_of_kind(weighted_kind(rng, &FULL_MIX_WEIGHTS), rng)
}

/// A kind drawn with the given weights.
pub(crate) fn weighted_kind(rng: &mut impl Rng, weights: &[(ActionKind, u32)]) -> ActionKind {
    let total: u32 = weights.iter().map(|w| w.1).sum();
    let mut pick = rng.random_range(0..total);
    for &(kind, w) in weights {
        if pick < w {
            return kind;
        }
        pick -= w;
    }
    ActionKind::Walk
}

/// Draws the parameters of an action of `kind`.
pub fn action_of_kind(kind: ActionKind, rng: &mut impl Rng) -> Action {
    let curve = |rng: &mut dyn rand::RngCore| -> f32 {
        if rng.random_bool(0.25) {
            let deg = rng.random_range(45.0..120.0);
            if rng.random_bool(0.5) {
                deg
            } else {
                -deg
            }
        } else {
            0.0
        }
    };
    let travel = |gait: Gait, lo: f32, hi: f32, rng: &mut dyn rand::RngCore| {
        let pace = Pace::random(rng);
        Action::Travel {
            gait,
            pace,
            speed_mps: lo + (hi - lo) * pace.fraction(rng),
            curve_deg: curve(rng),
        }
    };
    match kind {
        ActionKind::Walk => travel(Gait::Walk, WALK_SPEED_MPS.0, WALK_SPEED_MPS.1, rng),
        ActionKind::Jog => travel(Gait::Jog, JOG_SPEED_MPS.0, JOG_SPEED_MPS.1, rng),
        ActionKind::Run => travel(Gait::Run, RUN_SPEED_MPS.0, RUN_SPEED_MPS.1, rng),
        ActionKind::Sidestep => Action::Sidestep {
            side: Side::random(rng),
            speed_mps: rng.random_range(0.4..0.7),
        },
        ActionKind::WalkBackwards => {
            let pace = Pace::random(rng);
            Action::WalkBackwards {
                pace,
                speed_mps: 0.5 + 0.4 * pace.fraction(rng),
            }
        }
        ActionKind::Turn => Action::Turn {
            side: Side::random(rng),
            degrees: [45.0, 90.0, 90.0, 180.0, 180.0, 360.0][rng.random_range(0..6)],
        },
        ActionKind::Jump => Action::Jump {
            reps: rng.random_range(1..=3),
            forward_m: if rng.random_bool(0.5) {
                rng.random_range(0.3..0.6)
            } else {
                0.0
            },
            height_m: rng.random_range(0.12..0.3),
        },
        ActionKind::Squat => Action::Squat {
            reps: rng.random_range(1..=3),
            depth_m: rng.random_range(0.25..0.45),
        },
        ActionKind::Wave => Action::Wave {
            hands: Hands::random(rng),
            hz: rng.random_range(1.5..2.5),
        },
        ActionKind::RaiseArms => Action::RaiseArms {
            hands: Hands::random(rng),
            style: [
                RaiseStyle::Overhead,
                RaiseStyle::Forward,
                RaiseStyle::Sideways,
            ][rng.random_range(0..3)],
        },
        ActionKind::Kick => Action::Kick {
            side: Side::random(rng),
            reps: rng.random_range(1..=2),
            height_m: rng.random_range(0.35..0.7),
        },
        ActionKind::Idle => Action::Idle,
        ActionKind::LookAround => Action::LookAround {
            sweeps: rng.random_range(1..=2),
        },
        ActionKind::Sit => Action::Sit {
            drop_m: rng.random_range(0.36..0.46),
            stand_up: rng.random_bool(0.4),
        },
        ActionKind::StandUp => Action::StandUp {
            drop_m: rng.random_range(0.36..0.46),
        },
        ActionKind::Crouch => Action::Crouch {
            depth_m: rng.random_range(0.42..0.55),
            stand_up: rng.random_bool(0.4),
        },
        ActionKind::Circle => Action::Circle {
            side: Side::random(rng),
            speed_mps: rng.random_range(0.8..1.2),
        },
    }
}

/// Natural duration of an action in frames (repetitions make it longer).
pub fn natural_frames(action: &Action, rng: &mut impl Rng) -> usize {
    let seconds = match action {
        Action::Travel { .. } => rng.random_range(2.0..5.0),
        Action::Sidestep { .. } => rng.random_range(1.8..3.5),
        Action::WalkBackwards { .. } => rng.random_range(2.0..4.0),
        Action::Turn { degrees, .. } => 0.9 + degrees / 200.0,
        Action::Jump { reps, .. } => 0.6 + 1.0 * *reps as f32,
        Action::Squat { reps, .. } => 0.5 + 1.7 * *reps as f32,
        Action::Wave { .. } => rng.random_range(1.8..3.2),
        Action::RaiseArms { .. } => rng.random_range(1.8..3.0),
        Action::Kick { reps, .. } => 0.6 + 1.1 * *reps as f32,
        Action::Idle => rng.random_range(1.5..3.0),
        Action::LookAround { sweeps } => 0.8 + 1.6 * *sweeps as f32,
        Action::Sit { stand_up: true, .. } | Action::Crouch { stand_up: true, .. } => {
            rng.random_range(3.5..5.0)
        }
        Action::Sit { .. } | Action::Crouch { .. } => rng.random_range(2.5..4.0),
        Action::StandUp { .. } => rng.random_range(2.0..3.0),
        Action::Circle { .. } => rng.random_range(5.0..6.0),
    };
    (seconds * FPS).round() as usize
}

/// Fewest frames an action can be squeezed into without breaking what its caption says.
pub(crate) fn min_frames(action: &Action) -> usize {
    let seconds = match action {
        Action::Travel { .. } | Action::Sidestep { .. } | Action::WalkBackwards { .. } => 1.6,
        Action::Turn { degrees, .. } => 0.8 + degrees / 250.0,
        Action::Jump { reps, .. } => 0.4 + 0.9 * *reps as f32,
        Action::Squat { reps, .. } => 0.3 + 1.4 * *reps as f32,
        Action::Kick { reps, .. } => 0.4 + 1.0 * *reps as f32,
        Action::LookAround { sweeps } => 0.6 + 1.3 * *sweeps as f32,
        Action::Sit { stand_up: true, .. } | Action::Crouch { stand_up: true, .. } => 2.6,
        Action::Sit { .. } | Action::Crouch { .. } | Action::StandUp { .. } => 1.6,
        // A full circle at a walk needs a few seconds or it becomes a turn on the spot.
        Action::Circle { .. } => 4.0,
        _ => 1.3,
    };
    (seconds * FPS).ceil() as usize
}

/// Draws a program of 1–3 segments lasting `MIN_FRAMES..=MAX_FRAMES` frames.
pub fn sample_program(rng: &mut impl Rng) -> Program {
    let count = match rng.random_range(0..20) {
        0..=6 => 1,
        7..=15 => 2,
        _ => 3,
    };
    let mut actions: Vec<Action> = Vec::with_capacity(count);
    while actions.len() < count {
        let action = sample_action(rng);
        // Two idles or two identical kinds in a row read badly in a caption.
        if actions.last().is_some_and(|a| a.kind() == action.kind()) {
            continue;
        }
        actions.push(action);
    }
    let mut frames: Vec<usize> = actions.iter().map(|a| natural_frames(a, rng)).collect();
    fit_total(&actions, &mut frames);
    Program::back_to_back(actions, frames)
}

/// Stretches or squeezes segment lengths so the total lies in `MIN_FRAMES..=MAX_FRAMES`, never
/// below an action's minimum; drops trailing segments when even the minimums do not fit.
fn fit_total(actions: &[Action], frames: &mut Vec<usize>) {
    let mins: Vec<usize> = actions.iter().map(min_frames).collect();
    for (f, &m) in frames.iter_mut().zip(&mins) {
        *f = (*f).max(m);
    }
    while frames.len() > 1 && mins[..frames.len()].iter().sum::<usize>() > MAX_FRAMES {
        frames.pop();
    }
    let total: usize = frames.iter().sum();
    if total > MAX_FRAMES {
        let mut excess = total - MAX_FRAMES;
        for (f, &m) in frames.iter_mut().zip(&mins).rev() {
            let cut = excess.min(f.saturating_sub(m));
            *f -= cut;
            excess -= cut;
        }
        if excess > 0 {
            // A single action whose minimum exceeds the cap: clamp it (only extreme parameters).
            frames[0] = frames[0].saturating_sub(excess).max(MIN_FRAMES);
        }
    }
    let total: usize = frames.iter().sum();
    if total < MIN_FRAMES {
        *frames.last_mut().expect("at least one segment") += MIN_FRAMES - total;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn programs_respect_length_limits_and_cover_the_clip() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..500 {
            let p = sample_program(&mut rng);
            assert!(
                (MIN_FRAMES..=MAX_FRAMES).contains(&p.frames),
                "{}",
                p.frames
            );
            assert_eq!(p.segments.first().unwrap().start, 0);
            assert_eq!(p.segments.last().unwrap().end(), p.frames);
            for w in p.segments.windows(2) {
                assert_eq!(w[0].end(), w[1].start);
                assert_ne!(w[0].action.kind(), w[1].action.kind());
            }
        }
    }

    #[test]
    fn every_full_mix_kind_is_drawn() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..400 {
            seen.extend(sample_program(&mut rng).kinds());
        }
        // The full mix keeps the 13 kinds of issue #4 (its clips, and so the published numbers
        // of docs/results.md, stay as they were); the everyday kinds come with later mixes.
        assert_eq!(seen.len(), FULL_MIX_WEIGHTS.len());
        assert!(seen
            .iter()
            .all(|k| FULL_MIX_WEIGHTS.iter().any(|w| w.0 == *k)));
    }
}
