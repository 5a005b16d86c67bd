//! Which caption lines of a clip training draws from: the dataset's own lines, the lines that
//! Semantic Enhancement appended (paper §3.1), or both.

use serde::{Deserialize, Serialize};

use semboost_enhance::caption::SENTENCE_OPENING;

/// The caption pool of every training sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CaptionChoice {
    /// Only lines without an enhancement sentence (the baseline's captions).
    Original,
    /// Only enhanced lines; a sample without one falls back to its original lines, so an
    /// un-enhanced clip still trains.
    Enhanced,
    /// Every line of the caption file.
    #[default]
    All,
}

/// Whether `text` carries the sentence Semantic Enhancement appends ("During the process, …").
pub fn is_enhanced_caption(text: &str) -> bool {
    text.contains(SENTENCE_OPENING.trim_end())
}

/// The captions of one sample that `choice` keeps (never empty when `texts` is not).
pub fn select_captions(texts: &[String], choice: CaptionChoice) -> Vec<String> {
    let (enhanced, original): (Vec<&String>, Vec<&String>) =
        texts.iter().partition(|t| is_enhanced_caption(t));
    let keep = match choice {
        CaptionChoice::All => texts.iter().collect(),
        CaptionChoice::Original if !original.is_empty() => original,
        CaptionChoice::Enhanced if !enhanced.is_empty() => enhanced,
        // A sample whose every line is of the other kind keeps them rather than vanishing.
        _ => texts.iter().collect(),
    };
    keep.into_iter().cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines() -> Vec<String> {
        vec![
            "a person walks forward.".into(),
            "a person walks forward. During the process, the person moves to north.".into(),
        ]
    }

    #[test]
    fn splits_original_and_enhanced_lines() {
        assert_eq!(
            select_captions(&lines(), CaptionChoice::Original),
            lines()[..1]
        );
        assert_eq!(
            select_captions(&lines(), CaptionChoice::Enhanced),
            lines()[1..]
        );
        assert_eq!(select_captions(&lines(), CaptionChoice::All), lines());
    }

    #[test]
    fn falls_back_when_a_kind_is_missing() {
        let only_original = lines()[..1].to_vec();
        assert_eq!(
            select_captions(&only_original, CaptionChoice::Enhanced),
            only_original
        );
    }
}
