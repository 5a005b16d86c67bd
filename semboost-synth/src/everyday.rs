//! The *everyday mix* of the procedural dataset (issue #22): programs for the prompts a newcomer
//! types first — walk forward or backwards, turn left / right / around, walk in a circle, sit
//! down, stand up, crouch, jump, kick with either leg, raise one or both arms, wave, stand still —
//! mostly one action per clip, with a share of two- and three-action stories (the README's "walks
//! forward, then turns left and waves" among them), every clip within the model's window.
//!
//! Against the demo mix ([`super::demo`]) it adds the seated and crouched poses and the circle
//! walk, weights single actions up (a short prompt names one action, and a small model learns an
//! action best from clips that show only it), stands still for whole clips (so "stands still"
//! learns not to drift) and captions each clip with six paraphrases of the richer
//! [`super::wording`] vocabulary instead of three.

use rand::Rng;

use super::action::{
    min_frames, weighted_kind, Action, ActionKind, Gait, Program, Tempo, WALK_SPEED_MPS,
};
use super::demo::{actions_without_repeats, demo_action, fit_lengths};

/// Action weights of the everyday mix: the yardstick's actions (models/check_motion.py) first.
/// Jump, wave, circle and turn are weighted up (fine-tune stage 6, models/TRAINING.md): they are
/// the actions the shipped model learned last, or not at all.
const EVERYDAY_WEIGHTS: [(ActionKind, u32); 17] = [
    (ActionKind::Walk, 12),
    (ActionKind::Jog, 2),
    (ActionKind::Run, 3),
    (ActionKind::Sidestep, 2),
    (ActionKind::WalkBackwards, 8),
    (ActionKind::Turn, 18),
    (ActionKind::Jump, 26),
    (ActionKind::Squat, 3),
    (ActionKind::Wave, 34),
    (ActionKind::RaiseArms, 9),
    (ActionKind::Kick, 9),
    (ActionKind::Idle, 8),
    (ActionKind::LookAround, 2),
    (ActionKind::Sit, 8),
    (ActionKind::StandUp, 5),
    (ActionKind::Crouch, 7),
    (ActionKind::Circle, 14),
];

/// Share of clips that are one action.
const SINGLE_SHARE: f64 = 0.6;
/// Share of clips that are a walk-first story (walk → turn → wave, …).
const STORY_SHARE: f64 = 0.12;
/// Share of "sits down, then stands up" clips among the rest.
const SIT_THEN_STAND_SHARE: f64 = 0.08;
/// Lowest jump apex (m): both feet must clearly leave the floor.
const MIN_JUMP_HEIGHT_M: f32 = 0.22;
/// Fastest walk or circle (m/s): faster, a locked cadence's stance leaves the trailing foot out of
/// reach and the planner adds catch-up steps, which would break the shared rhythm again.
pub(crate) const MAX_WALK_MPS: f32 = 1.15;
/// Every wave swings at this rate, so waves agree in phase (with [`Tempo::Locked`]'s reasons).
pub(crate) const WAVE_HZ: f32 = 2.0;

/// Draws an everyday-mix program lasting `MIN_FRAMES..=max_frames` frames.
pub fn sample_everyday_program(rng: &mut impl Rng, max_frames: usize) -> Program {
    let max_frames = max_frames.clamp(super::action::MIN_FRAMES, super::action::MAX_FRAMES);
    let mut actions = if rng.random_bool(SINGLE_SHARE) {
        vec![everyday_action(weighted_kind(rng, &EVERYDAY_WEIGHTS), rng)]
    } else if rng.random_bool(STORY_SHARE / (1.0 - SINGLE_SHARE)) {
        story(rng)
    } else if rng.random_bool(SIT_THEN_STAND_SHARE) {
        let drop_m = rng.random_range(0.36..0.46);
        vec![
            Action::Sit {
                drop_m,
                stand_up: false,
            },
            Action::StandUp { drop_m },
        ]
    } else {
        sequence(rng)
    };
    make_continuous(&mut actions);
    while actions.len() > 1 && actions.iter().map(min_frames).sum::<usize>() > max_frames {
        actions.pop();
        make_continuous(&mut actions);
    }
    let mut frames = fit_lengths(&actions, max_frames, rng);
    if let [Action::Jump { .. }] = actions[..] {
        // Locked jumps keep their beat however long the segment, so a jump clip may fill the
        // window (standing after the last jump), as a 6 s "jumps" prompt asks for: stretched
        // to fit, its reps would stop short at 2 × their natural 1.6–3.6 s.
        frames[0] = rng.random_range(frames[0]..=max_frames.max(frames[0]));
    }
    Program::back_to_back(actions, frames).with_tempo(Tempo::Locked)
}

/// The demo mix's walk-first stories (the README's command among them).
fn story(rng: &mut impl Rng) -> Vec<Action> {
    let walk = everyday_action(ActionKind::Walk, rng);
    let turn = everyday_action(ActionKind::Turn, rng);
    match rng.random_range(0..10) {
        0..=5 => vec![walk, turn, everyday_action(ActionKind::Wave, rng)],
        6..=7 => vec![walk, turn],
        _ => vec![walk, everyday_action(ActionKind::Sit, rng)],
    }
}

/// 2–3 actions from the everyday weights, no kind twice in a row.
fn sequence(rng: &mut impl Rng) -> Vec<Action> {
    let count = if rng.random_bool(0.75) { 2 } else { 3 };
    actions_without_repeats(count, &EVERYDAY_WEIGHTS, everyday_action, rng)
}

/// An action of `kind` with the demo mix's tweaks (one-hand waves as often as two-hand ones),
/// clear jumps, and waves at one rate.
fn everyday_action(kind: ActionKind, rng: &mut impl Rng) -> Action {
    let mut action = demo_action(kind, rng);
    match &mut action {
        Action::Jump { height_m, .. } => {
            *height_m = height_m.max(rng.random_range(MIN_JUMP_HEIGHT_M..0.32));
        }
        Action::Wave { hz, .. } => *hz = WAVE_HZ,
        Action::Travel {
            gait: Gait::Walk,
            speed_mps,
            ..
        } => {
            let (slowest, fastest) = WALK_SPEED_MPS;
            let share = (*speed_mps - slowest) / (fastest - slowest);
            *speed_mps = slowest + share * (MAX_WALK_MPS - slowest);
        }
        Action::Circle { speed_mps, .. } => *speed_mps = speed_mps.min(MAX_WALK_MPS),
        _ => {}
    }
    action
}

/// Makes the poses join up: a clip only stands up from a seat it sat on (or from its start), and a
/// sit or crouch that is not the end (nor followed by standing up) rises again within its segment.
fn make_continuous(actions: &mut [Action]) {
    for i in 0..actions.len() {
        let seated_before = i > 0
            && matches!(
                actions[i - 1],
                Action::Sit {
                    stand_up: false,
                    ..
                }
            );
        if let Action::StandUp { drop_m } = actions[i] {
            if i > 0 && !seated_before {
                actions[i] = Action::Sit {
                    drop_m,
                    stand_up: true,
                };
            }
        }
        let rises_next = matches!(actions.get(i + 1), Some(Action::StandUp { .. }));
        let last = i + 1 == actions.len();
        match &mut actions[i] {
            Action::Sit { stand_up, .. } if !last && !rises_next => *stand_up = true,
            Action::Crouch { stand_up, .. } if !last => *stand_up = true,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::MIN_FRAMES;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeMap;

    #[test]
    fn everyday_programs_fit_the_window_and_join_up() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..2000 {
            let p = sample_everyday_program(&mut rng, 120);
            assert!((MIN_FRAMES..=120).contains(&p.frames), "{}", p.frames);
            assert_eq!(p.segments.last().unwrap().end(), p.frames);
            for (i, seg) in p.segments.iter().enumerate() {
                let next = p.segments.get(i + 1).map(|s| &s.action);
                match &seg.action {
                    Action::StandUp { .. } if i > 0 => assert!(matches!(
                        p.segments[i - 1].action,
                        Action::Sit {
                            stand_up: false,
                            ..
                        }
                    )),
                    Action::Sit {
                        stand_up: false, ..
                    } => assert!(next.is_none() || matches!(next, Some(Action::StandUp { .. }))),
                    Action::Crouch {
                        stand_up: false, ..
                    } => assert!(next.is_none()),
                    _ => {}
                }
            }
        }
    }

    /// Frames at which the feet lift off in a walk of `speed_mps` lasting `frames`, as (frame,
    /// foot), first `n`.
    fn walk_lift_offs(
        frames: usize,
        speed_mps: f32,
        tempo: Tempo,
        n: usize,
    ) -> Vec<(usize, usize)> {
        use crate::action::{Gait, Pace};
        use crate::{gait::plan_steps, trajectory::plan_trajectory};
        let walk = Action::Travel {
            gait: Gait::Walk,
            pace: Pace::Normal,
            speed_mps,
            curve_deg: 0.0,
        };
        let program = Program::back_to_back(vec![walk], vec![frames]).with_tempo(tempo);
        let traj = plan_trajectory(&program, glam::Vec2::ZERO, 0.0);
        let plan = plan_steps(&program, &traj, 0.11);
        let mut lift_offs: Vec<(usize, usize)> = (0..2)
            .flat_map(|foot| plan.steps[foot].iter().map(move |s| (s.start, foot)))
            .collect();
        lift_offs.sort();
        lift_offs.truncate(n);
        lift_offs
    }

    #[test]
    fn locked_tempo_times_jumps_and_walks_alike_in_every_clip() {
        use crate::gait::jump_phases;
        let takeoff = |frames: usize, tempo: Tempo| {
            let jump = Action::Jump {
                reps: 1,
                forward_m: 0.0,
                height_m: 0.25,
            };
            let program = Program::back_to_back(vec![jump], vec![frames]);
            jump_phases(&program.segments[0], 1, 0, 0.25, tempo).takeoff
        };
        assert_eq!(takeoff(72, Tempo::Locked), takeoff(120, Tempo::Locked));
        assert_ne!(takeoff(72, Tempo::Free), takeoff(120, Tempo::Free));
        // Slow and brisk walks of different lengths lift the same feet at the same frames.
        let slow = walk_lift_offs(81, 0.75, Tempo::Locked, 6);
        assert_eq!(slow.len(), 6, "{slow:?}");
        assert_eq!(slow[0].1, 0, "the left foot leads: {slow:?}");
        assert_eq!(slow, walk_lift_offs(120, MAX_WALK_MPS, Tempo::Locked, 6));
        assert_ne!(
            walk_lift_offs(81, 0.75, Tempo::Free, 6),
            walk_lift_offs(120, 1.4, Tempo::Free, 6)
        );
        // And the everyday mix uses that tempo, with one wave rate, and single jumps as long
        // as the window.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut longest_single_jump = 0;
        for _ in 0..2000 {
            let p = sample_everyday_program(&mut rng, 120);
            if p.kinds() == [ActionKind::Jump] {
                longest_single_jump = longest_single_jump.max(p.frames);
            }
            assert_eq!(p.tempo, Tempo::Locked);
            for seg in &p.segments {
                if let Action::Wave { hz, .. } = seg.action {
                    assert_eq!(hz, WAVE_HZ);
                }
            }
        }
        assert!(longest_single_jump >= 115, "{longest_single_jump}");
    }

    #[test]
    fn every_kind_appears_and_single_actions_dominate() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut singles: BTreeMap<ActionKind, usize> = BTreeMap::new();
        let mut single_clips = 0;
        let n = 3000;
        for _ in 0..n {
            let p = sample_everyday_program(&mut rng, 120);
            if let [only] = p.kinds()[..] {
                *singles.entry(only).or_default() += 1;
                single_clips += 1;
            }
        }
        assert!(single_clips > n / 2, "{single_clips}");
        assert_eq!(singles.len(), ActionKind::ALL.len(), "{singles:?}");
        for kind in [
            ActionKind::Sit,
            ActionKind::Crouch,
            ActionKind::Circle,
            ActionKind::Idle,
            ActionKind::Kick,
        ] {
            // ≈ 60 % single × weight share: at least 2 % of all clips each.
            assert!(singles[&kind] > n / 50, "{kind:?}: {}", singles[&kind]);
        }
    }
}
