//! The *compass mix* (issue #37): the everyday mix ([`super::everyday`]) filled with what
//! SemanticBoost's enhanced captions describe and the everyday mix lacks, so that a model trained
//! on it meets every status a caption can name (measured by `scripts/status-coverage.py` on the
//! enhanced draw; the numbers are in models/TRAINING.md, "The compass mix").
//!
//! Measured on 4000 everyday clips: the first travel leg already points at each of the eight
//! compass directions equally (a clip starts at a random heading), but only 7 % of clips travel
//! two or three legs, and the left forearm is "left front" or "left" in 80 % of its statuses —
//! never "front", "right front", "right", "back" or "right back", because the unmentioned arm
//! poses are the few a relaxed arm takes. So the compass mix draws
//!
//! - [`PATH_SHARE`] *paths*: one to three straight legs at walking, jogging or running speed with
//!   a turn of 45–180° between two legs ("walks, turns left, then jogs"), which the enhancer
//!   words as "moves to the east, then the north";
//! - [`ARM_SHARE`] *arm clips*: standing, waving with the right hand, or walking, one or two
//!   segments, whose left forearm holds a pose from the whole reachable range (the statuses come
//!   only from the enhanced line, as the paper intends);
//! - the rest from the everyday mix;
//!
//! and every clip holds its unmentioned arm poses from [`ArmStyles::Wide`]. Head statuses need no
//! fill: half the everyday clips already look left, right, up or down (`body::random_gaze`).

use rand::Rng;

use super::action::{
    Action, ArmStyles, Gait, Hands, Pace, Program, Side, Tempo, JOG_SPEED_MPS, RUN_SPEED_MPS,
    WALK_SPEED_MPS,
};
use super::demo::fit_lengths;
use super::everyday::{sample_everyday_program, MAX_WALK_MPS, WAVE_HZ};

/// Share of clips that are travel paths.
pub const PATH_SHARE: f64 = 0.3;
/// Share of clips that show the left forearm's statuses.
pub const ARM_SHARE: f64 = 0.2;

/// Draws a compass-mix program lasting `MIN_FRAMES..=max_frames` frames.
pub fn sample_compass_program(rng: &mut impl Rng, max_frames: usize) -> Program {
    let max_frames = max_frames.clamp(super::action::MIN_FRAMES, super::action::MAX_FRAMES);
    let draw: f64 = rng.random();
    let program = if draw < PATH_SHARE {
        fitted(path(rng), max_frames, rng)
    } else if draw < PATH_SHARE + ARM_SHARE {
        fitted(arm_clip(rng), max_frames, rng)
    } else {
        sample_everyday_program(rng, max_frames)
    };
    program.with_arm_styles(ArmStyles::Wide)
}

/// `actions` with segment lengths fitted to the window, in the everyday mix's rhythm.
fn fitted(mut actions: Vec<Action>, max_frames: usize, rng: &mut impl Rng) -> Program {
    while actions.len() > 1
        && actions.iter().map(super::action::min_frames).sum::<usize>() > max_frames
    {
        actions.pop();
    }
    let frames = fit_lengths(&actions, max_frames, rng);
    Program::back_to_back(actions, frames).with_tempo(Tempo::Locked)
}

/// One to three straight legs of one gait, a turn between two legs.
fn path(rng: &mut impl Rng) -> Vec<Action> {
    let legs = match rng.random_range(0..100) {
        0..40 => 1,
        40..75 => 2,
        _ => 3,
    };
    let gait = match rng.random_range(0..100) {
        0..60 => Gait::Walk,
        60..85 => Gait::Jog,
        _ => Gait::Run,
    };
    let mut actions = Vec::with_capacity(2 * legs - 1);
    for leg in 0..legs {
        if leg > 0 {
            actions.push(Action::Turn {
                side: if rng.random_bool(0.5) {
                    Side::Left
                } else {
                    Side::Right
                },
                degrees: [45.0, 90.0, 90.0, 135.0, 180.0][rng.random_range(0..5)],
            });
        }
        actions.push(leg_of(gait, rng));
    }
    actions
}

/// A straight leg: walking within the everyday mix's locked-cadence speeds, jogging or running.
fn leg_of(gait: Gait, rng: &mut impl Rng) -> Action {
    let (slowest, fastest) = match gait {
        Gait::Walk => (WALK_SPEED_MPS.0, MAX_WALK_MPS),
        Gait::Jog => JOG_SPEED_MPS,
        Gait::Run => RUN_SPEED_MPS,
    };
    Action::Travel {
        gait,
        pace: Pace::Normal,
        speed_mps: rng.random_range(slowest..fastest),
        curve_deg: 0.0,
    }
}

/// Standing, waving with the right hand or walking, in one or two segments (each segment holds
/// its own left-forearm pose).
fn arm_clip(rng: &mut impl Rng) -> Vec<Action> {
    let first = arm_clip_action(rng);
    if rng.random_bool(0.4) {
        vec![first, arm_clip_action(rng)]
    } else {
        vec![first]
    }
}

fn arm_clip_action(rng: &mut impl Rng) -> Action {
    match rng.random_range(0..10) {
        0..5 => Action::Idle,
        5..8 => Action::Wave {
            hands: Hands::One(Side::Right),
            hz: WAVE_HZ,
        },
        _ => leg_of(Gait::Walk, rng),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::{ActionKind, MIN_FRAMES};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn compass_programs_fit_the_window_and_hold_wide_arm_poses() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..1000 {
            let p = sample_compass_program(&mut rng, 196);
            assert!((MIN_FRAMES..=196).contains(&p.frames), "{}", p.frames);
            assert_eq!(p.segments.last().unwrap().end(), p.frames);
            assert_eq!(p.arm_styles, ArmStyles::Wide);
        }
    }

    #[test]
    fn paths_have_one_to_three_legs_with_turns_between() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut legs_seen = [0usize; 4];
        for _ in 0..600 {
            let actions = path(&mut rng);
            let kinds: Vec<ActionKind> = actions.iter().map(Action::kind).collect();
            let legs = kinds.iter().filter(|k| k.is_travelling()).count();
            legs_seen[legs] += 1;
            for (i, kind) in kinds.iter().enumerate() {
                assert_eq!(*kind == ActionKind::Turn, i % 2 == 1, "{kinds:?}");
            }
        }
        assert_eq!(legs_seen[0], 0);
        assert!(legs_seen[1..].iter().all(|&n| n > 100), "{legs_seen:?}");
    }
}
