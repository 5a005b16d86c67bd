//! Caption vocabularies of the procedural dataset. *Classic* is the issue-#4 grammar of
//! [`super::caption`] (three paraphrases a clip, present tense, "a person" / "the man" …).
//! *Everyday* (issue #22, the everyday mix) widens it the way people phrase a prompt: more
//! synonyms per action ("takes a seat", "turns to face the other way", "kicks out with his left
//! foot"), more subjects ("a woman", "somebody", with her/she), and three tenses ("walks",
//! "is walking", "walked") — so that a prompt does not have to match a training caption word for
//! word for the learned word-level text encoder to place it.
//!
//! Tense is changed on verb *positions* (the first word of a verb phrase and a verb right after
//! "and" / "then"), through [`VERBS`], so nouns that look like verbs ("does two squats") stay.

use rand::seq::IndexedRandom;
use rand::Rng;

use super::action::{Action, Gait, Hands, Pace};

/// Number of paraphrases written per clip in the classic wording.
pub const CAPTIONS_PER_CLIP: usize = 3;

/// A caption vocabulary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wording {
    /// The issue-#4 grammar (every mix before the everyday one).
    #[default]
    Classic,
    /// The richer vocabulary of the everyday mix.
    Everyday,
}

impl Wording {
    /// Paraphrases written per clip.
    pub fn captions_per_clip(self) -> usize {
        match self {
            Wording::Classic => CAPTIONS_PER_CLIP,
            Wording::Everyday => 6,
        }
    }
}

/// Verb forms `(third person, -ing, past, lemma)` of every verb the vocabularies put in a verb
/// position.
pub const VERBS: &[(&str, &str, &str, &str)] = &[
    ("walks", "walking", "walked", "walk"),
    ("strolls", "strolling", "strolled", "stroll"),
    ("jogs", "jogging", "jogged", "jog"),
    ("does", "doing", "did", "do"),
    ("runs", "running", "ran", "run"),
    ("sprints", "sprinting", "sprinted", "sprint"),
    ("dashes", "dashing", "dashed", "dash"),
    ("sidesteps", "sidestepping", "sidestepped", "sidestep"),
    ("steps", "stepping", "stepped", "step"),
    ("shuffles", "shuffling", "shuffled", "shuffle"),
    ("moves", "moving", "moved", "move"),
    ("backs", "backing", "backed", "back"),
    ("turns", "turning", "turned", "turn"),
    ("makes", "making", "made", "make"),
    ("spins", "spinning", "spun", "spin"),
    ("jumps", "jumping", "jumped", "jump"),
    ("leaps", "leaping", "leapt", "leap"),
    ("hops", "hopping", "hopped", "hop"),
    ("squats", "squatting", "squatted", "squat"),
    ("crouches", "crouching", "crouched", "crouch"),
    ("bends", "bending", "bent", "bend"),
    ("waves", "waving", "waved", "wave"),
    ("raises", "raising", "raised", "raise"),
    ("kicks", "kicking", "kicked", "kick"),
    ("lifts", "lifting", "lifted", "lift"),
    ("puts", "putting", "put", "put"),
    ("holds", "holding", "held", "hold"),
    ("stretches", "stretching", "stretched", "stretch"),
    ("stands", "standing", "stood", "stand"),
    ("stays", "staying", "stayed", "stay"),
    ("remains", "remaining", "remained", "remain"),
    ("looks", "looking", "looked", "look"),
    ("glances", "glancing", "glanced", "glance"),
    ("sits", "sitting", "sat", "sit"),
    ("takes", "taking", "took", "take"),
    ("has", "having", "had", "have"),
    ("gets", "getting", "got", "get"),
    ("rises", "rising", "rose", "rise"),
    ("goes", "going", "went", "go"),
    ("circles", "circling", "circled", "circle"),
    ("ducks", "ducking", "ducked", "duck"),
    ("lowers", "lowering", "lowered", "lower"),
    ("pivots", "pivoting", "pivoted", "pivot"),
    ("rotates", "rotating", "rotated", "rotate"),
    ("veers", "veering", "veered", "veer"),
    ("waits", "waiting", "waited", "wait"),
    ("heads", "heading", "headed", "head"),
    ("faces", "facing", "faced", "face"),
];

/// The lemma of a verb form of [`VERBS`] (for the part-of-speech tagger).
pub fn verb_lemma(word: &str) -> Option<&'static str> {
    VERBS
        .iter()
        .find(|(s, ing, past, _)| *s == word || *ing == word || *past == word)
        .map(|v| v.3)
}

/// Grammatical tense of a caption.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Tense {
    Present,
    Progressive,
    Past,
}

/// A subject and whether it is female (her / she instead of his / he).
pub(super) fn subject(wording: Wording, rng: &mut impl Rng) -> (&'static str, bool) {
    const CLASSIC: [&str; 6] = [
        "a person",
        "a man",
        "someone",
        "the person",
        "a person",
        "the man",
    ];
    const EVERYDAY: [(&str, bool); 10] = [
        ("a person", false),
        ("a person", false),
        ("someone", false),
        ("the person", false),
        ("a man", false),
        ("the man", false),
        ("a woman", true),
        ("the woman", true),
        ("somebody", false),
        ("a guy", false),
    ];
    match wording {
        Wording::Classic => (*CLASSIC.choose(rng).expect("non-empty"), false),
        Wording::Everyday => *EVERYDAY.choose(rng).expect("non-empty"),
    }
}

/// Her / she for a female subject.
pub(super) fn for_subject(caption: String, female: bool) -> String {
    if !female {
        return caption;
    }
    caption
        .split(' ')
        .map(|w| match w {
            "his" | "him" => "her",
            "himself" => "herself",
            "he" => "she",
            other => other,
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `phrase` (third person present) in `tense`.
pub(super) fn in_tense(phrase: &str, tense: Tense) -> String {
    if tense == Tense::Present {
        return phrase.to_string();
    }
    let words: Vec<&str> = phrase.split(' ').collect();
    let Some(first) = VERBS.iter().find(|v| v.0 == words[0]) else {
        // A phrase that does not start with a known verb ("side steps") stays as it is.
        return phrase.to_string();
    };
    let form = |v: &(&str, &'static str, &'static str, &str)| match tense {
        Tense::Progressive => v.1,
        _ => v.2,
    };
    let mut out: Vec<String> = Vec::with_capacity(words.len() + 1);
    if tense == Tense::Progressive {
        out.push("is".into());
    }
    out.push(form(first).into());
    for i in 1..words.len() {
        let after_link = matches!(words[i - 1], "and" | "then");
        match VERBS.iter().find(|v| v.0 == words[i]) {
            Some(v) if after_link => out.push(form(v).into()),
            _ => out.push(words[i].into()),
        }
    }
    out.join(" ")
}

fn pick(rng: &mut impl Rng, options: &[&str]) -> String {
    options.choose(rng).copied().unwrap_or("").to_string()
}

/// "twice" / "three times" after a phrase.
fn with_times(phrase: String, reps: u32) -> String {
    match reps {
        0 | 1 => phrase,
        2 => format!("{phrase} twice"),
        _ => format!("{phrase} three times"),
    }
}

/// An everyday wording of `action` beyond the classic ones (none for the rarer kinds).
pub(super) fn extra_phrase(action: &Action, rng: &mut impl Rng) -> Option<String> {
    let phrase = match action {
        Action::Travel {
            gait: Gait::Walk,
            pace,
            ..
        } => {
            let verb = pick(
                rng,
                &[
                    "goes forward",
                    "moves forward",
                    "walks straight",
                    "takes a few steps forward",
                    "heads forward",
                    "walks on",
                ],
            );
            match pace {
                Pace::Slow => format!("{verb} slowly"),
                Pace::Fast => format!("{verb} quickly"),
                Pace::Normal => verb,
            }
        }
        Action::WalkBackwards { .. } => pick(
            rng,
            &[
                "walks back",
                "goes backwards",
                "steps back",
                "takes a few steps back",
                "moves back",
                "walks in reverse",
            ],
        ),
        Action::Turn { side, degrees } => {
            let options: &[&str] = if *degrees < 60.0 {
                &["turns a bit to the {s}"]
            } else if *degrees < 135.0 {
                &[
                    "turns towards the {s}",
                    "pivots to the {s}",
                    "rotates to the {s}",
                    "turns to face the {s}",
                    "turns to the {s} side",
                ]
            } else if *degrees < 270.0 {
                &[
                    "turns round",
                    "turns to face the other way",
                    "turns to face backwards",
                    "does an about turn",
                    "turns all the way back",
                    "rotates 180 degrees",
                    "turns around to face behind him",
                    "does a quick 180",
                    "does a 180 turn",
                ]
            } else {
                return None;
            };
            pick(rng, options).replace("{s}", side.word())
        }
        Action::Circle { side, .. } => pick(
            rng,
            &[
                "goes around in a circle",
                "walks in a circular path",
                "walks round in a circle",
                "moves in a circle",
                "walks in a big circle",
                "walks in a circle to his {s}",
            ],
        )
        .replace("{s}", side.word()),
        Action::Jump {
            reps, forward_m, ..
        } => {
            let verb = if *forward_m > 0.0 {
                pick(
                    rng,
                    &["does a jump forward", "leaps ahead", "jumps forward high"],
                )
            } else {
                pick(
                    rng,
                    &[
                        "jumps into the air",
                        "leaps up",
                        "jumps up high",
                        "does a jump",
                        "jumps with both feet",
                        "leaps into the air",
                        "hops in place",
                        "hops up and down",
                        "hops on the spot",
                        "hops on both feet",
                    ],
                )
            };
            with_times(verb, *reps)
        }
        Action::Wave { hands, .. } => match hands {
            Hands::One(side) => pick(
                rng,
                &[
                    "waves at someone with his {s} hand",
                    "waves hi with his {s} hand",
                    "waves goodbye with the {s} hand",
                    "waves the {s} hand",
                ],
            )
            .replace("{s}", side.word()),
            Hands::Both => pick(
                rng,
                &[
                    "waves hello with both hands",
                    "waves both hands in the air",
                    "waves his arms",
                ],
            ),
        },
        Action::RaiseArms { hands, .. } => match hands {
            Hands::One(side) => pick(
                rng,
                &[
                    "lifts his {s} arm",
                    "puts his {s} hand up",
                    "raises the {s} arm",
                    "raises his {s} hand",
                ],
            )
            .replace("{s}", side.word()),
            Hands::Both => pick(
                rng,
                &[
                    "raises both arms",
                    "lifts both arms up",
                    "puts both hands up",
                    "raises his hands in the air",
                    "puts his hands up",
                    "lifts his arms",
                ],
            ),
        },
        Action::Kick { side, reps, .. } => with_times(
            pick(
                rng,
                &[
                    "kicks with the {s} leg",
                    "kicks out with his {s} foot",
                    "does a {s} kick",
                    "kicks the {s} leg out",
                    "kicks forward with his {s} leg",
                    "kicks with the {s} foot",
                ],
            )
            .replace("{s}", side.word()),
            *reps,
        ),
        Action::Idle => pick(
            rng,
            &[
                "stands still without moving",
                "just stands there",
                "stands in one spot",
                "waits in place",
                "stays in one place",
                "stands quietly",
            ],
        ),
        Action::Sit {
            stand_up: false, ..
        } => pick(
            rng,
            &[
                "sits",
                "lowers himself onto a chair",
                "sits down on a bench",
                "has a seat",
            ],
        ),
        Action::Sit { stand_up: true, .. } => pick(
            rng,
            &[
                "sits down briefly and gets up again",
                "sits on a chair and then stands up",
            ],
        ),
        Action::StandUp { .. } => pick(
            rng,
            &[
                "gets up",
                "rises to his feet",
                "gets to his feet",
                "stands up from a chair",
                "gets up from sitting",
                "rises from his seat",
                "gets up out of the seat",
            ],
        ),
        Action::Crouch {
            stand_up: false, ..
        } => pick(
            rng,
            &["ducks down", "crouches", "bends down low", "gets down low"],
        ),
        Action::Crouch { stand_up: true, .. } => pick(
            rng,
            &["ducks down and gets back up", "crouches and then stands up"],
        ),
        _ => return None,
    };
    Some(phrase)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::caption::caption_in;
    use crate::everyday::sample_everyday_program;
    use crate::pos::unknown_words;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn tenses_change_verb_positions_only() {
        assert_eq!(
            in_tense("raises his left hand and waves", Tense::Progressive),
            "is raising his left hand and waving"
        );
        assert_eq!(in_tense("does two squats", Tense::Past), "did two squats");
        assert_eq!(
            in_tense("sits on a chair and then gets up", Tense::Past),
            "sat on a chair and then got up"
        );
        assert_eq!(
            in_tense("side steps to his left", Tense::Past),
            "side steps to his left"
        );
        assert_eq!(in_tense("walks forward", Tense::Present), "walks forward");
    }

    #[test]
    fn a_female_subject_gets_her_pronouns() {
        assert_eq!(
            for_subject(
                "a woman waves his right hand. after that, he sits".into(),
                true
            ),
            "a woman waves her right hand. after that, she sits"
        );
        assert_eq!(
            for_subject("a man waves his hand".into(), false),
            "a man waves his hand"
        );
    }

    #[test]
    fn everyday_captions_are_varied_and_use_known_words() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut distinct = std::collections::BTreeSet::new();
        let (mut past, mut progressive, mut female) = (0, 0, 0);
        let mut unknown = std::collections::BTreeSet::new();
        for _ in 0..1500 {
            let p = sample_everyday_program(&mut rng, 120);
            let c = caption_in(&p, Wording::Everyday, &mut rng);
            unknown.extend(unknown_words(&c));
            let lower = c.to_lowercase();
            past += usize::from(VERBS.iter().any(|v| lower.contains(&format!(" {} ", v.2))));
            progressive += usize::from(lower.contains(" is "));
            female += usize::from(lower.contains("woman"));
            distinct.insert(c);
        }
        assert!(
            unknown.is_empty(),
            "words missing from the lexicon: {unknown:?}"
        );
        assert!(distinct.len() > 1000, "{}", distinct.len());
        assert!(
            past > 150 && progressive > 150 && female > 150,
            "{past} {progressive} {female}"
        );
    }

    #[test]
    fn every_verb_form_is_tagged_as_a_verb() {
        for (s, ing, past, lemma) in VERBS {
            for form in [s, ing, past] {
                assert_eq!(verb_lemma(form), Some(*lemma), "{form}");
            }
        }
    }
}
