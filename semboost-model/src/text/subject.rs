//! Subject canonicalisation: the learned tokenizer's normaliser that reads "somebody", "a man",
//! "the woman", "a guy" … as "a person" / "the person".
//!
//! Why: the subject of an everyday motion caption carries no motion (HumanML3D's skeleton has no
//! sex, age or build), yet a small word-level encoder trained from scratch has to learn that
//! "somebody hops" and "a man hops" mean the same thing from the few captions where both forms
//! meet a verb. It does not always: the shipped stage-8 encoder reads "somebody hops" as standing
//! still while "a man hops" jumps (models/TRAINING.md, "Tried and not shipped": the "somebody hops" probe). Folding every subject
//! into the dataset's most frequent one (HumanML3D and our synthetic captions are mostly "a
//! person …") removes that nuisance before the encoder sees the words, for the same words in
//! training and at inference, because the rule lives in `tokenizer.json` as Hugging Face
//! `Replace` normalisers after `Lowercase`.
//!
//! The rule works on lower-cased words, whole words only:
//! - an indefinite pronoun ("someone", "somebody", "anyone", "anybody") becomes "a person";
//! - a person noun ([`PERSON_NOUNS`]) becomes "person", keeping its determiner ("the woman" →
//!   "the person", "this guy" → "this person"), and "an person" (from "an individual") becomes
//!   "a person".
//!
//! Pronouns ("he", "she") and possessives ("his", "her") are kept: they are rarer, and "her"
//! is both. Nouns that also name a shape ("figure" in "a figure eight") are not in the list.

use tokenizers::normalizers::replace::{Replace, ReplacePattern};
use tokenizers::normalizers::{Lowercase, NormalizerWrapper, Sequence};

use super::TextError;

/// Indefinite pronouns that become "a person".
pub const INDEFINITE_SUBJECTS: [&str; 4] = ["someone", "somebody", "anyone", "anybody"];

/// Nouns for a person that become "person".
pub const PERSON_NOUNS: [&str; 13] = [
    "man",
    "woman",
    "guy",
    "lady",
    "girl",
    "boy",
    "gentleman",
    "dude",
    "kid",
    "child",
    "human",
    "individual",
    "adult",
];

/// The `(regex, replacement)` pairs, applied in order after lower-casing.
fn rules() -> [(String, &'static str); 3] {
    [
        (whole_words(&INDEFINITE_SUBJECTS), "a person"),
        (whole_words(&PERSON_NOUNS), "person"),
        (r"\ban person\b".to_string(), "a person"),
    ]
}

fn whole_words(words: &[&str]) -> String {
    format!(r"\b(?:{})\b", words.join("|"))
}

/// The learned tokenizer's normaliser: `Lowercase`, then, when `canonical_subjects`, the
/// subject rules as `Replace` normalisers.
pub fn caption_normalizer(canonical_subjects: bool) -> Result<NormalizerWrapper, TextError> {
    if !canonical_subjects {
        return Ok(Lowercase.into());
    }
    let mut steps: Vec<NormalizerWrapper> = vec![Lowercase.into()];
    for (pattern, content) in rules() {
        let replace = Replace::new(ReplacePattern::Regex(pattern), content)
            .map_err(|e| TextError::tokenizer(None, format!("subject rule: {e}")))?;
        steps.push(replace.into());
    }
    Ok(Sequence::new(steps).into())
}

/// Whether `normalizer` is exactly [`caption_normalizer`]`(true)` (compared as the JSON
/// `tokenizer.json` stores).
pub fn is_canonical_subject_normalizer(normalizer: Option<&NormalizerWrapper>) -> bool {
    let expected = caption_normalizer(true)
        .ok()
        .map(|n| serde_json::to_value(n).ok());
    let actual = normalizer.map(|n| serde_json::to_value(n).ok());
    matches!((expected, actual), (Some(Some(e)), Some(Some(a))) if e == a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokenizers::{NormalizedString, Normalizer};

    fn canonical(text: &str) -> String {
        let mut normalized = NormalizedString::from(text);
        caption_normalizer(true)
            .unwrap()
            .normalize(&mut normalized)
            .unwrap();
        normalized.get().to_string()
    }

    #[test]
    fn subjects_become_a_person() {
        assert_eq!(canonical("Somebody hops"), "a person hops");
        assert_eq!(canonical("a woman does a 180"), "a person does a 180");
        assert_eq!(
            canonical("The Guy is turning around"),
            "the person is turning around"
        );
        assert_eq!(canonical("an individual sits down"), "a person sits down");
        assert_eq!(
            canonical("the man's left hand waves at someone"),
            "the person's left hand waves at a person"
        );
    }

    #[test]
    fn only_whole_words_change() {
        assert_eq!(
            canonical("a person manages a mandolin"),
            "a person manages a mandolin"
        );
        assert_eq!(
            canonical("he walks in a figure eight"),
            "he walks in a figure eight"
        );
        assert_eq!(canonical("humanoid kidding"), "humanoid kidding");
    }

    #[test]
    fn without_the_rules_it_only_lower_cases() {
        let mut normalized = NormalizedString::from("Somebody Hops");
        caption_normalizer(false)
            .unwrap()
            .normalize(&mut normalized)
            .unwrap();
        assert_eq!(normalized.get(), "somebody hops");
        assert!(!is_canonical_subject_normalizer(Some(
            &caption_normalizer(false).unwrap()
        )));
        assert!(is_canonical_subject_normalizer(Some(
            &caption_normalizer(true).unwrap()
        )));
        assert!(!is_canonical_subject_normalizer(None));
    }
}
