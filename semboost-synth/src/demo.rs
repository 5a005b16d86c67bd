//! The *demo mix* of the procedural dataset: programs drawn for the vocabulary of the shipped
//! demo model (walk forward / backwards, turn left / right / around, wave, jump, and the README's
//! "walks forward, then turns left and waves"), every clip fitting the model's window so that the
//! reference crop never cuts an action that the caption names.
//!
//! The full mix ([`super::action::sample_program`]) imitates HumanML3D: clips up to 199 frames,
//! 13 action kinds weighted like its locomotion-heavy captions. A 64-wide model trained for half an
//! hour on a 5–6 s window learns that mix poorly: half its clips are longer than the window (the
//! crop shows part of what the caption says), a 180° turn is in ~6 % of the clips and
//! "walk, turn, wave" in none. The demo mix keeps every kind (so the vocabulary stays) but
//! weights the demo actions up, adds a share of walk-then-turn-then-wave *stories*, and stretches
//! or squeezes segments so a clip lasts 60–100 % of the window.

use rand::Rng;

use super::action::{
    action_of_kind, min_frames, natural_frames, weighted_kind, Action, ActionKind, Gait, Hands,
    Program, Side, MAX_FRAMES, MIN_FRAMES,
};

/// Share of demo clips that are a walk-first story (walk → turn → wave, walk → turn, …).
const STORY_SHARE: f64 = 0.3;
/// Shortest demo clip as a share of the window: generation fills the whole window, so clips
/// should be near that length, yet lengths must vary for the model to handle shorter requests.
const SHORTEST_SHARE: f32 = 0.6;
/// Most a segment is slowed down to reach the drawn length (twice as slow still reads right).
const MAX_STRETCH: f32 = 2.0;
/// Walks that curve in the demo mix (the full mix: 25 %); "walks forward" should go straight.
const CURVE_PROBABILITY: f64 = 0.1;
/// Lowest jump apex in the demo mix (m): the full mix's 0.12 m hop hardly reads as a jump.
const MIN_JUMP_HEIGHT_M: f32 = 0.2;

/// Action weights of the demo mix: the demo vocabulary first, every other kind still present.
const DEMO_WEIGHTS: [(ActionKind, u32); 13] = [
    (ActionKind::Walk, 20),
    (ActionKind::Jog, 3),
    (ActionKind::Run, 4),
    (ActionKind::Sidestep, 4),
    (ActionKind::WalkBackwards, 9),
    (ActionKind::Turn, 18),
    (ActionKind::Jump, 13),
    (ActionKind::Squat, 4),
    (ActionKind::Wave, 15),
    (ActionKind::RaiseArms, 5),
    (ActionKind::Kick, 4),
    (ActionKind::Idle, 3),
    (ActionKind::LookAround, 3),
];

/// Turn angles of the demo mix: quarter and half turns dominate ("turns left", "turns around").
const DEMO_TURN_DEGREES: [f32; 8] = [45.0, 90.0, 90.0, 90.0, 180.0, 180.0, 180.0, 360.0];

/// Draws a demo-mix program lasting `MIN_FRAMES..=max_frames` frames (`max_frames` is clamped to
/// `MIN_FRAMES..=MAX_FRAMES`).
pub fn sample_demo_program(rng: &mut impl Rng, max_frames: usize) -> Program {
    let max_frames = max_frames.clamp(MIN_FRAMES, MAX_FRAMES);
    let mut actions = if rng.random_bool(STORY_SHARE) {
        story(rng)
    } else {
        random_actions(rng)
    };
    // Keep what fits: a story's walk and turn come first, so they survive a short window.
    while actions.len() > 1 && actions.iter().map(min_frames).sum::<usize>() > max_frames {
        actions.pop();
    }
    let frames = fit_lengths(&actions, max_frames, rng);
    Program::back_to_back(actions, frames)
}

/// A walk-first story: walk → turn → wave (the README's command), walk → turn, walk → wave,
/// walk → jump, or turn → walk.
fn story(rng: &mut impl Rng) -> Vec<Action> {
    let walk = demo_action(ActionKind::Walk, rng);
    let turn = demo_action(ActionKind::Turn, rng);
    match rng.random_range(0..20) {
        0..=7 => vec![walk, turn, demo_action(ActionKind::Wave, rng)],
        8..=12 => vec![walk, turn],
        13..=14 => vec![walk, demo_action(ActionKind::Wave, rng)],
        15..=16 => vec![walk, demo_action(ActionKind::Jump, rng)],
        _ => vec![turn, walk],
    }
}

/// 1–3 actions from the demo weights, no kind twice in a row.
fn random_actions(rng: &mut impl Rng) -> Vec<Action> {
    let count = match rng.random_range(0..20) {
        0..=7 => 1,
        8..=15 => 2,
        _ => 3,
    };
    actions_without_repeats(count, &DEMO_WEIGHTS, demo_action, rng)
}

/// `count` actions of kinds drawn with `weights`, no kind twice in a row, each made by `make`.
pub(super) fn actions_without_repeats<R: Rng>(
    count: usize,
    weights: &[(ActionKind, u32)],
    make: fn(ActionKind, &mut R) -> Action,
    rng: &mut R,
) -> Vec<Action> {
    let mut actions: Vec<Action> = Vec::with_capacity(count);
    while actions.len() < count {
        let kind = weighted_kind(rng, weights);
        if actions.last().is_some_and(|a| a.kind() == kind) {
            continue;
        }
        actions.push(make(kind, rng));
    }
    actions
}

/// An action of `kind` with the demo mix's parameter tweaks (straight walks, quarter and half
/// turns, clear jumps, waves mostly with one hand).
pub(super) fn demo_action(kind: ActionKind, rng: &mut impl Rng) -> Action {
    let mut action = action_of_kind(kind, rng);
    match &mut action {
        Action::Travel {
            gait: Gait::Walk,
            curve_deg,
            ..
        } if !rng.random_bool(CURVE_PROBABILITY) => *curve_deg = 0.0,
        Action::Turn { degrees, .. } => {
            *degrees = DEMO_TURN_DEGREES[rng.random_range(0..DEMO_TURN_DEGREES.len())];
        }
        Action::Jump { height_m, .. } if *height_m < MIN_JUMP_HEIGHT_M => {
            *height_m = rng.random_range(MIN_JUMP_HEIGHT_M..0.3);
        }
        Action::Wave { hands, .. } if *hands == Hands::Both && rng.random_bool(0.5) => {
            *hands = Hands::One(if rng.random_bool(0.6) {
                Side::Right
            } else {
                Side::Left
            });
        }
        _ => {}
    }
    action
}

/// Segment lengths: natural lengths (never below an action's minimum), scaled so the clip lasts
/// a drawn `SHORTEST_SHARE..=1` of `max_frames` — squeezing only the slack above the minimums,
/// stretching by at most [`MAX_STRETCH`].
pub(super) fn fit_lengths(actions: &[Action], max_frames: usize, rng: &mut impl Rng) -> Vec<usize> {
    let mins: Vec<usize> = actions.iter().map(min_frames).collect();
    let mut frames: Vec<usize> = actions
        .iter()
        .zip(&mins)
        .map(|(a, &m)| natural_frames(a, rng).max(m))
        .collect();
    let min_total: usize = mins.iter().sum();
    let shortest = ((max_frames as f32 * SHORTEST_SHARE) as usize).max(MIN_FRAMES);
    let target = rng
        .random_range(shortest.min(max_frames)..=max_frames)
        .max(min_total);
    let total: usize = frames.iter().sum();
    if total > target {
        let slack = (total - min_total) as f32;
        let keep = (target - min_total) as f32 / slack.max(1.0);
        for (f, &m) in frames.iter_mut().zip(&mins) {
            *f = m + ((*f - m) as f32 * keep).floor() as usize;
        }
    } else if total < target {
        let k = (target as f32 / total as f32).min(MAX_STRETCH);
        for f in frames.iter_mut() {
            *f = (*f as f32 * k).floor() as usize;
        }
    }
    // Rounding: bring the total inside MIN_FRAMES..=max_frames via the longest segment.
    let total: usize = frames.iter().sum();
    let longest = (0..frames.len()).max_by_key(|&i| frames[i]).unwrap_or(0);
    if total < MIN_FRAMES {
        frames[longest] += MIN_FRAMES - total;
    } else if total > max_frames {
        // Only a single action whose minimum exceeds a tiny window gets cut below its minimum.
        frames[longest] -= (total - max_frames).min(frames[longest] - 1);
    }
    frames
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::caption::captions;
    use crate::mix::Mix;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeSet;

    #[test]
    fn demo_programs_fit_the_window_and_cover_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for max in [MIN_FRAMES, 100, 120, MAX_FRAMES] {
            for _ in 0..300 {
                let p = sample_demo_program(&mut rng, max);
                assert!(
                    (MIN_FRAMES..=max).contains(&p.frames),
                    "{max}: {}",
                    p.frames
                );
                assert_eq!(p.segments.last().unwrap().end(), p.frames);
                for w in p.segments.windows(2) {
                    assert_eq!(w[0].end(), w[1].start);
                    assert_ne!(w[0].action.kind(), w[1].action.kind());
                }
                for s in &p.segments {
                    assert!(s.frames >= min_frames(&s.action).min(max), "{s:?}");
                }
            }
        }
    }

    #[test]
    fn demo_mix_keeps_every_kind_and_tells_the_readme_story() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut kinds = BTreeSet::new();
        let mut stories = 0;
        let mut around = 0;
        for _ in 0..600 {
            let p = sample_demo_program(&mut rng, 120);
            kinds.extend(p.kinds());
            stories +=
                usize::from(p.kinds() == [ActionKind::Walk, ActionKind::Turn, ActionKind::Wave]);
            around += captions(&p, 3, &mut rng)
                .iter()
                .filter(|c| c.contains("turns around"))
                .count();
        }
        assert_eq!(kinds.len(), DEMO_WEIGHTS.len());
        // 30 % stories × 8/20 walk-turn-wave ≈ 12 % of 600 clips.
        assert!(stories > 40, "{stories}");
        assert!(around > 30, "{around}");
    }

    #[test]
    fn bad_window_is_reported() {
        semboost_motion::assert_err!(Mix::Demo { max_frames: 10 }.check(), Err(m) if m.contains("demo mix: max_frames must lie in 40..=199, got 10"));
        assert!(Mix::Demo { max_frames: 120 }.check().is_ok());
        assert!(Mix::Full.check().is_ok());
    }
}
