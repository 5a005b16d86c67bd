//! HumanML3D-style captions for a program: a subject, one verb phrase per action, joined by
//! "then" / "and then" / "after that". Three paraphrases per clip differ in subject, verbs,
//! adverbs and connectives.
//!
//! By design the captions never name the compass heading, the head direction or where the
//! forearms are held (the body style layer of [`super::body`] varies those independently), so
//! the Semantic Enhancement of paper §3.1 has true facts to add. Every word used here is in the
//! part-of-speech lexicon of [`super::pos`].

use rand::seq::IndexedRandom;
use rand::Rng;

use super::action::{Action, Gait, Hands, Pace, Program, RaiseStyle, Side};
use super::wording::{self, extra_phrase, in_tense, Tense, Wording};

/// How many times to redraw when a paraphrase repeats an earlier one.
const MAX_REDRAWS: usize = 24;

/// `count` distinct captions for `program` (fewer only if the vocabulary runs out).
pub fn captions(program: &Program, count: usize, rng: &mut impl Rng) -> Vec<String> {
    captions_in(program, count, Wording::Classic, rng)
}

/// [`captions`] in the vocabulary `wording`.
pub fn captions_in(
    program: &Program,
    count: usize,
    wording: Wording,
    rng: &mut impl Rng,
) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(count);
    let mut tries = 0;
    while out.len() < count && tries < count * MAX_REDRAWS {
        tries += 1;
        let c = caption_in(program, wording, rng);
        if !out.contains(&c) {
            out.push(c);
        }
    }
    while out.len() < count {
        out.push(out[out.len() - 1].clone());
    }
    out
}

/// One caption.
pub fn caption(program: &Program, rng: &mut impl Rng) -> String {
    caption_in(program, Wording::Classic, rng)
}

/// One caption in the vocabulary `wording`.
pub fn caption_in(program: &Program, wording: Wording, rng: &mut impl Rng) -> String {
    let (subject, female) = wording::subject(wording, rng);
    let phrases = verb_phrases(program, wording, rng);
    let body = match phrases.as_slice() {
        [a] => format!("{subject} {a}"),
        [a, b] => match rng.random_range(0..5) {
            0 => format!("{subject} {a}, then {b}"),
            1 => format!("{subject} {a} and then {b}"),
            2 => format!("{subject} {a}. after that, he {b}"),
            3 => format!("{subject} {a} and {b}"),
            _ => format!("first {subject} {a}, then he {b}"),
        },
        [a, b, c, ..] => match rng.random_range(0..4) {
            0 => format!("{subject} {a}, {b}, and then {c}"),
            1 => format!("{subject} {a}, then {b} and finally {c}"),
            2 => format!("{subject} {a}, then he {b}, then {c}"),
            _ => format!("first {subject} {a}, next he {b}, and finally {c}"),
        },
        [] => format!("{subject} stands still"),
    };
    let mut text = format!("{}.", wording::for_subject(body, female));
    if rng.random_bool(0.5) {
        // About half of HumanML3D's captions start with a capital letter.
        let mut chars = text.chars();
        if let Some(first) = chars.next() {
            text = first.to_uppercase().chain(chars).collect();
        }
    }
    text
}

fn pick<'a>(rng: &mut impl Rng, options: &[&'a str]) -> &'a str {
    options.choose(rng).copied().unwrap_or("")
}

fn side_word(side: Side) -> &'static str {
    side.word()
}

/// "twice", "three times" (empty for one).
fn times(reps: u32) -> &'static str {
    match reps {
        0 | 1 => "",
        2 => "twice",
        3 => "three times",
        _ => "several times",
    }
}

fn join(parts: &[&str]) -> String {
    parts
        .iter()
        .filter(|p| !p.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join(" ")
}

fn pace_adverb(pace: Pace, rng: &mut impl Rng) -> &'static str {
    match pace {
        Pace::Slow => pick(rng, &["slowly", "at a slow pace", "leisurely", "slowly"]),
        Pace::Normal => pick(rng, &["", "", "steadily", "at a normal pace"]),
        Pace::Fast => pick(rng, &["quickly", "briskly", "fast", "at a fast pace"]),
    }
}

fn curve_phrase(curve_deg: f32, rng: &mut impl Rng) -> String {
    if curve_deg.abs() < 1.0 {
        return String::new();
    }
    let side = if curve_deg > 0.0 { "left" } else { "right" };
    let template = pick(
        rng,
        &[
            "in a curve to the {s}",
            "while curving {s}",
            "and veers to the {s}",
            "along a path that bends {s}",
        ],
    );
    template.replace("{s}", side)
}

/// The verb phrase of one action (third person singular).
pub fn verb_phrase(action: &Action, rng: &mut impl Rng) -> String {
    match action {
        Action::Travel {
            gait,
            pace,
            curve_deg,
            ..
        } => {
            let verb = match gait {
                Gait::Walk => match pace {
                    Pace::Slow => pick(
                        rng,
                        &["walks forward", "strolls forward", "walks", "walks ahead"],
                    ),
                    _ => pick(
                        rng,
                        &[
                            "walks forward",
                            "walks",
                            "walks straight ahead",
                            "walks ahead",
                        ],
                    ),
                },
                Gait::Jog => pick(
                    rng,
                    &["jogs forward", "jogs", "jogs ahead", "does a light jog"],
                ),
                Gait::Run => match pace {
                    Pace::Fast => pick(
                        rng,
                        &["runs forward", "sprints forward", "runs", "dashes forward"],
                    ),
                    _ => pick(rng, &["runs forward", "runs", "runs ahead"]),
                },
            };
            let adverb =
                if *gait == Gait::Walk && *pace == Pace::Slow && verb.starts_with("strolls") {
                    ""
                } else {
                    pace_adverb(*pace, rng)
                };
            let curve = curve_phrase(*curve_deg, rng);
            join(&[verb, adverb, &curve])
        }
        Action::Sidestep { side, .. } => {
            let template = pick(
                rng,
                &[
                    "sidesteps to the {s}",
                    "steps sideways to the {s}",
                    "shuffles sideways to his {s}",
                    "moves sideways to the {s}",
                    "side steps to his {s}",
                ],
            );
            template.replace("{s}", side_word(*side))
        }
        Action::WalkBackwards { pace, .. } => {
            let verb = pick(
                rng,
                &[
                    "walks backwards",
                    "walks backward",
                    "steps backwards",
                    "backs up",
                    "moves backward",
                ],
            );
            join(&[verb, pace_adverb(*pace, rng)])
        }
        Action::Turn { side, degrees } => turn_phrase(*side, *degrees, rng),
        Action::Jump {
            reps, forward_m, ..
        } => {
            let verb = if *forward_m > 0.0 {
                pick(
                    rng,
                    &[
                        "jumps forward",
                        "leaps forward",
                        "hops forward",
                        "jumps ahead",
                    ],
                )
            } else {
                pick(
                    rng,
                    &["jumps", "jumps up", "jumps in place", "jumps on the spot"],
                )
            };
            join(&[verb, times(*reps)])
        }
        Action::Squat { reps, .. } => match (reps, rng.random_range(0..4)) {
            (1, 0) => "squats down".into(),
            (1, 1) => "does a squat".into(),
            (1, 2) => "crouches down and stands back up".into(),
            (1, _) => "bends his knees into a squat and stands up".into(),
            (2, 0) => "does two squats".into(),
            (3, 0) => "does three squats".into(),
            (n, 1) => join(&["squats down", times(*n)]),
            (n, _) => join(&["squats", times(*n)]),
        },
        Action::Wave { hands, .. } => match hands {
            Hands::One(side) => pick(
                rng,
                &[
                    "waves with his {s} hand",
                    "waves his {s} hand",
                    "waves hello with the {s} hand",
                    "raises his {s} hand and waves",
                ],
            )
            .replace("{s}", side_word(*side)),
            Hands::Both => pick(
                rng,
                &[
                    "waves with both hands",
                    "waves both arms",
                    "waves both hands",
                    "waves with both arms",
                ],
            )
            .into(),
        },
        Action::RaiseArms { hands, style } => raise_phrase(*hands, *style, rng),
        Action::Kick { side, reps, .. } => {
            let verb = pick(
                rng,
                &[
                    "kicks with his {s} leg",
                    "kicks his {s} foot forward",
                    "does a kick with the {s} leg",
                    "kicks forward with the {s} foot",
                ],
            )
            .replace("{s}", side_word(*side));
            join(&[&verb, times(*reps)])
        }
        Action::Idle => pick(
            rng,
            &[
                "stands still",
                "stands in place",
                "stays still",
                "remains standing",
                "stands idle",
            ],
        )
        .into(),
        Action::LookAround { .. } => pick(
            rng,
            &[
                "looks around",
                "looks around him",
                "glances around",
                "looks from side to side",
            ],
        )
        .into(),
        Action::Sit {
            stand_up: false, ..
        } => pick(
            rng,
            &[
                "sits down",
                "sits down on a chair",
                "takes a seat",
                "sits on a chair",
            ],
        )
        .into(),
        Action::Sit { stand_up: true, .. } => pick(
            rng,
            &[
                "sits down and stands back up",
                "sits on a chair and then gets up",
                "takes a seat and stands up again",
                "sits down for a moment and gets back up",
            ],
        )
        .into(),
        Action::StandUp { .. } => pick(
            rng,
            &[
                "stands up",
                "gets up from a chair",
                "rises from the chair",
                "stands up from sitting",
                "gets up from the seat",
                "stands up from his seat",
            ],
        )
        .into(),
        Action::Crouch {
            stand_up: false, ..
        } => pick(
            rng,
            &[
                "crouches down",
                "crouches low",
                "gets down into a crouch",
                "crouches down and stays low",
            ],
        )
        .into(),
        Action::Crouch { stand_up: true, .. } => pick(
            rng,
            &[
                "crouches down and stands back up",
                "crouches low and then rises",
                "goes down into a crouch and stands up again",
            ],
        )
        .into(),
        Action::Circle { side, .. } => pick(
            rng,
            &[
                "walks in a circle",
                "walks around in a circle",
                "walks in a circle to the {s}",
                "walks a full circle",
                "circles around",
            ],
        )
        .replace("{s}", side_word(*side)),
    }
}

fn turn_phrase(side: Side, degrees: f32, rng: &mut impl Rng) -> String {
    let s = side_word(side);
    let template = if degrees < 60.0 {
        pick(
            rng,
            &[
                "turns slightly to the {s}",
                "turns a little to the {s}",
                "turns slightly {s}",
            ],
        )
    } else if degrees < 135.0 {
        pick(
            rng,
            &[
                "turns {s}",
                "turns to the {s}",
                "makes a quarter turn to the {s}",
                "turns 90 degrees to the {s}",
                "turns to his {s}",
            ],
        )
    } else if degrees < 270.0 {
        pick(
            rng,
            &[
                "turns around",
                "turns around to the {s}",
                "does a half turn",
                "turns back around",
                "turns 180 degrees",
            ],
        )
    } else {
        pick(
            rng,
            &[
                "spins around in a full circle",
                "turns a full circle",
                "turns all the way around",
                "spins around once",
            ],
        )
    };
    template.replace("{s}", s)
}

fn raise_phrase(hands: Hands, style: RaiseStyle, rng: &mut impl Rng) -> String {
    let (arm, arms_word) = match hands {
        Hands::One(side) => (format!("his {} arm", side_word(side)), false),
        Hands::Both => (
            pick(
                rng,
                &["both arms", "both of his arms", "his arms", "both hands"],
            )
            .to_string(),
            true,
        ),
    };
    let template = match style {
        RaiseStyle::Overhead => pick(
            rng,
            &[
                "raises {a} above his head",
                "lifts {a} up high",
                "puts {a} up over his head",
                "raises {a} up",
            ],
        ),
        RaiseStyle::Forward => pick(
            rng,
            &[
                "raises {a} in front of him",
                "holds {a} out in front",
                "lifts {a} forward",
                "stretches {a} forward",
            ],
        ),
        RaiseStyle::Sideways => pick(
            rng,
            &[
                "raises {a} out to the side",
                "lifts {a} sideways",
                "stretches {a} out to the sides",
                "holds {a} out to the side",
            ],
        ),
    };
    let _ = arms_word;
    template.replace("{a}", &arm)
}

/// One verb phrase per segment: the classic phrase, or in the everyday vocabulary half the time
/// one of its extra wordings, all in one drawn tense.
pub(super) fn verb_phrases(program: &Program, wording: Wording, rng: &mut impl Rng) -> Vec<String> {
    let classic = |rng: &mut _| {
        program
            .segments
            .iter()
            .map(|s| verb_phrase(&s.action, rng))
            .collect::<Vec<_>>()
    };
    if wording == Wording::Classic {
        return classic(rng);
    }
    let tense = match rng.random_range(0..10) {
        0..=5 => Tense::Present,
        6..=7 => Tense::Progressive,
        _ => Tense::Past,
    };
    program
        .segments
        .iter()
        .map(|s| {
            let phrase = match extra_phrase(&s.action, rng) {
                Some(extra) if rng.random_bool(0.5) => extra,
                _ => verb_phrase(&s.action, rng),
            };
            in_tense(&phrase, tense)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::sample_program;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn paraphrases_are_distinct_and_never_name_compass_or_head_direction() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..300 {
            let p = sample_program(&mut rng);
            let caps = captions(&p, 3, &mut rng);
            assert_eq!(caps.len(), 3);
            assert!(caps[0] != caps[1] || caps[1] != caps[2]);
            for c in &caps {
                let lower = c.to_lowercase();
                for banned in [
                    "north",
                    "south",
                    "east",
                    "west",
                    "forearm",
                    "head to",
                    "looks left",
                    "looks up",
                    "looks down",
                ] {
                    assert!(!lower.contains(banned), "{c}");
                }
            }
        }
    }
}
