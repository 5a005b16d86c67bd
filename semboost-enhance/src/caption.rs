//! Putting the combined statuses into words (docs/design.md §Enhancement, after the authors'
//! example): `<caption>. During the process, the person moves to <trajectory>, the person looks
//! <head>, his left forearm moves to <forearm>.` Each clause appears only for a described part.

use super::arm::ArmStatus;
use super::body_direction::BodyDirection;
use super::combiner::{join_segments, Segment};
use super::head::HeadStatus;
use super::trajectory::TrajectoryStatus;
use super::Status;

/// The sentence that opens the added text.
pub const SENTENCE_OPENING: &str = "During the process, ";

/// Trajectory clause: "the person moves to the north, then the west, finally back to the
/// middle"; "the person stays in place all the time".
pub fn trajectory_clause(segments: &[Segment<TrajectoryStatus>], back_to_middle: bool) -> String {
    if let [Segment::Once(TrajectoryStatus::StaysInPlace)] = segments {
        return "the person stays in place all the time".into();
    }
    let mut segments = segments;
    if back_to_middle {
        // Standing still after coming back is what "back to the middle" already says.
        while let [rest @ .., Segment::Once(TrajectoryStatus::StaysInPlace)] = segments {
            segments = rest;
        }
    }
    let mut moving = false;
    let mut items: Vec<String> = segments
        .iter()
        .map(|segment| match segment {
            Segment::Once(s) => trajectory_item(*s, &mut moving),
            Segment::Repeated(cycle) => {
                let inner: Vec<String> = cycle
                    .iter()
                    .map(|s| trajectory_item(*s, &mut moving))
                    .collect();
                format!("{} repeatly", inner.join(", "))
            }
        })
        .collect();
    if back_to_middle {
        items.push(
            if items.is_empty() {
                "moves back to the middle"
            } else {
                "back to the middle"
            }
            .into(),
        );
    }
    format!("the person {}", join_segments(&items, back_to_middle))
}

/// "moves to the north" after a pause or at the start, "the north" while already moving.
fn trajectory_item(status: TrajectoryStatus, moving: &mut bool) -> String {
    match status {
        TrajectoryStatus::StaysInPlace => {
            *moving = false;
            "stays in place".into()
        }
        TrajectoryStatus::Moves(c) => {
            let text = if *moving {
                format!("the {}", c.word())
            } else {
                format!("moves to the {}", c.word())
            };
            *moving = true;
            text
        }
    }
}

/// Body direction clause: "the person faces the north, then the east"; constant: "the person
/// keeps facing the north all the time".
pub fn body_direction_clause(segments: &[Segment<BodyDirection>]) -> String {
    let word = |s: &BodyDirection| format!("the {}", s.label());
    match segments {
        [Segment::Once(s)] => format!("the person keeps facing {} all the time", word(s)),
        _ => format!("the person faces {}", render(segments, word)),
    }
}

/// Head clause: "the person looks forward downward, then leftward backward"; constant: "the
/// person keeps looking forward all the time".
pub fn head_clause(segments: &[Segment<HeadStatus>]) -> String {
    let word = |s: &HeadStatus| s.label().to_string();
    match segments {
        [Segment::Once(s)] => format!("the person keeps looking {} all the time", s.label()),
        _ => format!("the person looks {}", render(segments, word)),
    }
}

/// Arm clause for `subject` ("his left forearm", "his left hand", …): "his left forearm moves
/// to body's beside, then left front, left back repeatly"; constant: "his left forearm keeps at
/// body's beside all the time".
pub fn arm_clause(subject: &str, segments: &[Segment<ArmStatus>]) -> String {
    let word = |s: &ArmStatus| s.label().to_string();
    match segments {
        [Segment::Once(ArmStatus::RaiseUp)] => format!("{subject} keeps raised up all the time"),
        [Segment::Once(s)] => format!("{subject} keeps at {} all the time", s.label()),
        _ => format!("{subject} moves to {}", render(segments, word)),
    }
}

fn render<S>(segments: &[Segment<S>], word: impl Fn(&S) -> String) -> String {
    let items: Vec<String> = segments
        .iter()
        .map(|segment| match segment {
            Segment::Once(s) => word(s),
            Segment::Repeated(cycle) => {
                let inner: Vec<String> = cycle.iter().map(&word).collect();
                format!("{} repeatly", inner.join(", "))
            }
        })
        .collect();
    join_segments(&items, false)
}

/// "During the process, <clause>, <clause>." — `None` without clauses.
pub fn sentence(clauses: &[&str]) -> Option<String> {
    (!clauses.is_empty()).then(|| format!("{SENTENCE_OPENING}{}.", clauses.join(", ")))
}

/// `caption` with `sentence` appended: a full stop is added after the caption unless it already
/// ends a sentence; an empty caption gives the sentence alone.
pub fn append_sentence(caption: &str, sentence: &str) -> String {
    let caption = caption.trim();
    if caption.is_empty() {
        sentence.to_string()
    } else if caption.ends_with(['.', '!', '?']) {
        format!("{caption} {sentence}")
    } else {
        format!("{caption}. {sentence}")
    }
}

/// `word/POS` tokens of added text, in the HumanML3D `texts/` style (lemma, universal POS tag,
/// punctuation left out). The added sentences use a closed vocabulary, so a lexicon replaces a
/// tagger; a word outside it (never produced by this module) is tagged `X`.
pub fn tokens(text: &str) -> Vec<String> {
    text.split_whitespace()
        .flat_map(|raw| {
            let word = raw.trim_matches(|c: char| c.is_ascii_punctuation() && c != '\'');
            let word = word.to_ascii_lowercase();
            match word.strip_suffix("'s") {
                Some(stem) if !stem.is_empty() => vec![token(stem), "'s/PART".to_string()],
                _ if word.is_empty() => Vec::new(),
                _ => vec![token(&word)],
            }
        })
        .collect()
}

fn token(word: &str) -> String {
    let (lemma, pos) = match word {
        "during" | "to" | "in" | "at" | "beside" => (word, "ADP"),
        "the" | "his" | "all" => (word, "DET"),
        "process" | "person" | "place" | "time" | "middle" | "forearm" | "hand" | "body"
        | "front" | "north" | "south" | "east" | "west" => (word, "NOUN"),
        "moves" => ("move", "VERB"),
        "stays" => ("stay", "VERB"),
        "looks" | "looking" => ("look", "VERB"),
        "keeps" => ("keep", "VERB"),
        "faces" | "facing" => ("face", "VERB"),
        "raise" | "raised" => ("raise", "VERB"),
        "left" | "right" => (word, "ADJ"),
        "then" | "finally" | "back" | "up" | "forward" | "backward" | "leftward" | "rightward"
        | "upward" | "downward" | "repeatly" => (word, "ADV"),
        _ => (word, "X"),
    };
    format!("{lemma}/{pos}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::ArmDirection;
    use crate::head::{HeadPitch, HeadYaw};
    use crate::trajectory::Compass;

    #[test]
    fn the_authors_example_sentence() {
        let south = [Segment::Once(TrajectoryStatus::Moves(Compass::South))];
        let head = [
            Segment::Once(HeadStatus {
                yaw: HeadYaw::Forward,
                pitch: HeadPitch::Downward,
            }),
            Segment::Once(HeadStatus {
                yaw: HeadYaw::LeftwardBackward,
                pitch: HeadPitch::Level,
            }),
        ];
        let arm = [
            Segment::Once(ArmStatus::Beside),
            Segment::Repeated(vec![
                ArmStatus::Toward {
                    direction: ArmDirection::LeftFront,
                    up: false,
                },
                ArmStatus::Toward {
                    direction: ArmDirection::LeftBack,
                    up: false,
                },
            ]),
        ];
        let clauses = [
            trajectory_clause(&south, false),
            head_clause(&head),
            arm_clause("his left forearm", &arm),
        ];
        let clauses: Vec<&str> = clauses.iter().map(String::as_str).collect();
        let text = append_sentence("A person walks.", &sentence(&clauses).unwrap());
        assert_eq!(
            text,
            "A person walks. During the process, the person moves to the south, the person looks \
             forward downward, then leftward backward, his left forearm moves to body's beside, \
             then left front, left back repeatly."
        );
    }

    #[test]
    fn out_and_back_and_pauses() {
        let n = TrajectoryStatus::Moves(Compass::North);
        let s = TrajectoryStatus::Moves(Compass::South);
        let still = TrajectoryStatus::StaysInPlace;
        let segs = [Segment::Once(n), Segment::Once(s), Segment::Once(still)];
        assert_eq!(
            trajectory_clause(&segs, true),
            "the person moves to the north, then the south, finally back to the middle"
        );
        let segs = [Segment::Once(still), Segment::Once(n)];
        assert_eq!(
            trajectory_clause(&segs, false),
            "the person stays in place, then moves to the north"
        );
        assert_eq!(
            trajectory_clause(&[Segment::Once(still)], false),
            "the person stays in place all the time"
        );
    }

    #[test]
    fn tokens_of_added_text() {
        assert_eq!(
            tokens("During the process, his left forearm moves to body's beside."),
            [
                "during/ADP",
                "the/DET",
                "process/NOUN",
                "his/DET",
                "left/ADJ",
                "forearm/NOUN",
                "move/VERB",
                "to/ADP",
                "body/NOUN",
                "'s/PART",
                "beside/ADP"
            ]
        );
    }

    #[test]
    fn caption_punctuation() {
        assert_eq!(append_sentence("a man walks", "X."), "a man walks. X.");
        assert_eq!(append_sentence("a man walks. ", "X."), "a man walks. X.");
        assert_eq!(append_sentence("", "X."), "X.");
    }
}
