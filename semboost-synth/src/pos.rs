//! Part-of-speech tokens for the generated captions, in HumanML3D's `lemma/POS` form (the
//! reference tagged with spaCy: lower-case lemmas, universal POS tags, punctuation dropped, e.g.
//! `a/DET man/NOUN kick/VERB with/ADP his/DET left/ADJ leg/NOUN`).
//!
//! The captions come from a closed vocabulary ([`super::caption`]), so a lexicon plus one
//! context rule for "left"/"right" (adjective before a body part, noun after "the"/"his",
//! adverb after a verb) tags them exactly; unknown words get `OTHER`.

/// `(surface word, lemma, POS)` for every word the caption generator uses.
const LEXICON: &[(&str, &str, &str)] = &[
    ("a", "a", "DET"),
    ("the", "the", "DET"),
    ("his", "his", "DET"),
    ("all", "all", "DET"),
    ("both", "both", "DET"),
    ("person", "person", "NOUN"),
    ("man", "man", "NOUN"),
    ("someone", "someone", "PRON"),
    ("he", "he", "PRON"),
    ("him", "he", "PRON"),
    ("that", "that", "PRON"),
    ("first", "first", "ADV"),
    ("then", "then", "ADV"),
    ("next", "next", "ADV"),
    ("finally", "finally", "ADV"),
    ("and", "and", "CCONJ"),
    ("while", "while", "SCONJ"),
    ("after", "after", "ADP"),
    ("at", "at", "ADP"),
    ("in", "in", "ADP"),
    ("to", "to", "ADP"),
    ("along", "along", "ADP"),
    ("on", "on", "ADP"),
    ("into", "into", "ADP"),
    ("with", "with", "ADP"),
    ("from", "from", "ADP"),
    ("above", "above", "ADP"),
    ("over", "over", "ADP"),
    ("of", "of", "ADP"),
    ("walks", "walk", "VERB"),
    ("strolls", "stroll", "VERB"),
    ("jogs", "jog", "VERB"),
    ("does", "do", "VERB"),
    ("runs", "run", "VERB"),
    ("sprints", "sprint", "VERB"),
    ("dashes", "dash", "VERB"),
    ("curving", "curve", "VERB"),
    ("veers", "veer", "VERB"),
    ("bends", "bend", "VERB"),
    ("sidesteps", "sidestep", "VERB"),
    ("steps", "step", "VERB"),
    ("shuffles", "shuffle", "VERB"),
    ("moves", "move", "VERB"),
    ("backs", "back", "VERB"),
    ("turns", "turn", "VERB"),
    ("makes", "make", "VERB"),
    ("spins", "spin", "VERB"),
    ("jumps", "jump", "VERB"),
    ("leaps", "leap", "VERB"),
    ("hops", "hop", "VERB"),
    ("squats", "squat", "VERB"),
    ("crouches", "crouch", "VERB"),
    ("stands", "stand", "VERB"),
    ("standing", "stand", "VERB"),
    ("waves", "wave", "VERB"),
    ("raises", "raise", "VERB"),
    ("kicks", "kick", "VERB"),
    ("stays", "stay", "VERB"),
    ("remains", "remain", "VERB"),
    ("looks", "look", "VERB"),
    ("glances", "glance", "VERB"),
    ("lifts", "lift", "VERB"),
    ("puts", "put", "VERB"),
    ("holds", "hold", "VERB"),
    ("stretches", "stretch", "VERB"),
    ("forward", "forward", "ADV"),
    ("ahead", "ahead", "ADV"),
    ("straight", "straight", "ADV"),
    ("slowly", "slowly", "ADV"),
    ("leisurely", "leisurely", "ADV"),
    ("steadily", "steadily", "ADV"),
    ("quickly", "quickly", "ADV"),
    ("briskly", "briskly", "ADV"),
    ("fast", "fast", "ADV"),
    ("sideways", "sideways", "ADV"),
    ("backwards", "backwards", "ADV"),
    ("backward", "backward", "ADV"),
    ("up", "up", "ADV"),
    ("down", "down", "ADV"),
    ("slightly", "slightly", "ADV"),
    ("around", "around", "ADV"),
    ("back", "back", "ADV"),
    ("once", "once", "ADV"),
    ("twice", "twice", "ADV"),
    ("still", "still", "ADV"),
    ("high", "high", "ADV"),
    ("out", "out", "ADV"),
    ("light", "light", "ADJ"),
    ("slow", "slow", "ADJ"),
    ("quick", "quick", "ADJ"),
    ("normal", "normal", "ADJ"),
    ("little", "little", "ADJ"),
    ("half", "half", "ADJ"),
    ("full", "full", "ADJ"),
    ("several", "several", "ADJ"),
    ("idle", "idle", "ADJ"),
    ("jog", "jog", "NOUN"),
    ("pace", "pace", "NOUN"),
    ("curve", "curve", "NOUN"),
    ("path", "path", "NOUN"),
    ("side", "side", "NOUN"),
    ("sides", "side", "NOUN"),
    ("quarter", "quarter", "NOUN"),
    ("turn", "turn", "NOUN"),
    ("degrees", "degree", "NOUN"),
    ("circle", "circle", "NOUN"),
    ("way", "way", "NOUN"),
    ("spot", "spot", "NOUN"),
    ("place", "place", "NOUN"),
    ("times", "time", "NOUN"),
    ("squat", "squat", "NOUN"),
    ("knees", "knee", "NOUN"),
    ("hand", "hand", "NOUN"),
    ("hands", "hand", "NOUN"),
    ("arm", "arm", "NOUN"),
    ("arms", "arm", "NOUN"),
    ("leg", "leg", "NOUN"),
    ("foot", "foot", "NOUN"),
    ("kick", "kick", "NOUN"),
    ("head", "head", "NOUN"),
    ("front", "front", "NOUN"),
    ("hello", "hello", "INTJ"),
    ("two", "two", "NUM"),
    ("three", "three", "NUM"),
    ("90", "90", "NUM"),
    ("180", "180", "NUM"),
    // Words of the everyday vocabulary (synth::wording) and of the seated / crouched / circle
    // actions; verb forms come from wording::VERBS.
    ("an", "an", "DET"),
    ("one", "one", "NUM"),
    ("few", "few", "ADJ"),
    ("her", "her", "DET"),
    ("she", "she", "PRON"),
    ("herself", "herself", "PRON"),
    ("himself", "himself", "PRON"),
    ("somebody", "somebody", "PRON"),
    ("there", "there", "ADV"),
    ("woman", "woman", "NOUN"),
    ("guy", "guy", "NOUN"),
    ("is", "be", "AUX"),
    ("about", "about", "ADP"),
    ("behind", "behind", "ADP"),
    ("onto", "onto", "ADP"),
    ("towards", "towards", "ADP"),
    ("without", "without", "ADP"),
    ("for", "for", "ADP"),
    ("again", "again", "ADV"),
    ("briefly", "briefly", "ADV"),
    ("just", "just", "ADV"),
    ("quietly", "quietly", "ADV"),
    ("round", "round", "ADV"),
    ("low", "low", "ADV"),
    ("big", "big", "ADJ"),
    ("circular", "circular", "ADJ"),
    ("other", "other", "ADJ"),
    ("air", "air", "NOUN"),
    ("bench", "bench", "NOUN"),
    ("bit", "bit", "NOUN"),
    ("chair", "chair", "NOUN"),
    ("crouch", "crouch", "NOUN"),
    ("face", "face", "VERB"),
    ("feet", "foot", "NOUN"),
    ("jump", "jump", "NOUN"),
    ("moment", "moment", "NOUN"),
    ("reverse", "reverse", "NOUN"),
    ("seat", "seat", "NOUN"),
    ("goodbye", "goodbye", "INTJ"),
    ("hi", "hi", "INTJ"),
];

/// Words that make a following "left"/"right" an adjective.
const BODY_PARTS: [&str; 5] = ["hand", "arm", "leg", "foot", "side"];

/// Lower-case words of a caption, punctuation removed.
pub fn words(caption: &str) -> Vec<String> {
    caption
        .split_whitespace()
        .map(|w| {
            w.trim_matches(|c: char| !c.is_alphanumeric())
                .to_lowercase()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

fn lookup(word: &str) -> Option<(&'static str, &'static str)> {
    LEXICON
        .iter()
        .find(|(w, _, _)| *w == word)
        .map(|(_, lemma, pos)| (*lemma, *pos))
        .or_else(|| super::wording::verb_lemma(word).map(|lemma| (lemma, "VERB")))
}

/// `lemma/POS` tokens of a caption.
pub fn tag(caption: &str) -> Vec<String> {
    let ws = words(caption);
    (0..ws.len())
        .map(|i| {
            let w = ws[i].as_str();
            if w == "left" || w == "right" {
                let next = ws.get(i + 1).map(String::as_str);
                let prev = i.checked_sub(1).map(|p| ws[p].as_str());
                let pos = if next.is_some_and(|n| BODY_PARTS.contains(&n)) {
                    "ADJ"
                } else if matches!(prev, Some("the" | "his")) {
                    "NOUN"
                } else {
                    "ADV"
                };
                return format!("{w}/{pos}");
            }
            match lookup(w) {
                Some((lemma, pos)) => format!("{lemma}/{pos}"),
                None => format!("{w}/OTHER"),
            }
        })
        .collect()
}

/// Words of `caption` missing from the lexicon.
pub fn unknown_words(caption: &str) -> Vec<String> {
    words(caption)
        .into_iter()
        .filter(|w| w != "left" && w != "right" && lookup(w).is_none())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_like_humanml3d() {
        let toks = tag("A man kicks with his left leg, then turns left.");
        assert_eq!(
            toks.join(" "),
            "a/DET man/NOUN kick/VERB with/ADP his/DET left/ADJ leg/NOUN then/ADV turn/VERB left/ADV"
        );
        assert_eq!(tag("moves to the right")[3], "right/NOUN");
    }

    #[test]
    fn lexicon_has_no_duplicates() {
        for (i, (w, _, _)) in LEXICON.iter().enumerate() {
            assert!(LEXICON[i + 1..].iter().all(|(o, _, _)| o != w), "{w}");
        }
    }
}
