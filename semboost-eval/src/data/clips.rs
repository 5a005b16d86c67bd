//! The clips of one dataset split as the T2M evaluation dataset sees them
//! (`Text2MotionDatasetV2` of the reference, as `t2m_eval_wrapper`/MDM's `eval_humanml` use
//! it): every sample of the train-time list (the length filter, caption crops), raw 263
//! features, and its captions — the dataset's own lines, each paired with the line Semantic
//! Enhancement appended to it when the dataset is an enhanced copy.

use std::path::Path;

use semboost_enhance::caption::SENTENCE_OPENING;
use semboost_motion::dataset::{Caption, Dataset, FeatureSet, Split, TrainFilter};
use semboost_motion::features::Features;

use crate::error::EvalError;

/// Suffixes of the turned copies `semboost enhance --augment-rotations` writes.
const ROTATED_SUFFIXES: [&str; 3] = ["_rot90", "_rot180", "_rot270"];

/// One original caption and its enhanced variant.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalCaption {
    /// The dataset's caption (what the evaluator's text encoder reads).
    pub text: String,
    /// Its `word/POS` tokens.
    pub tokens: Vec<String>,
    /// The same caption with the enhancement sentence, when the dataset has one.
    pub enhanced: Option<String>,
}

impl EvalCaption {
    /// The text a model trained on `enhanced` captions (or not) is prompted with.
    pub fn prompt(&self, enhanced: bool) -> &str {
        match (&self.enhanced, enhanced) {
            (Some(e), true) => e,
            _ => &self.text,
        }
    }
}

/// One evaluation sample.
#[derive(Clone, Debug)]
pub struct EvalClip {
    /// `ID` or `ID#k` (a caption crop).
    pub name: String,
    /// Raw (not normalised) 263 features `(T, 263)`.
    pub features: Features,
    /// At least one caption.
    pub captions: Vec<EvalCaption>,
}

/// Which samples [`EvalSet::load`] keeps.
#[derive(Clone, Debug, Default)]
pub struct EvalSetOptions {
    /// The reference's length rule (40 ≤ frames < 200).
    pub filter: TrainFilter,
    /// Keep the `_rot90/180/270` copies of an augmented dataset.
    pub include_rotated: bool,
    /// Keep only the first N samples (after the length sort) — for quick runs.
    pub max_clips: Option<usize>,
}

/// The samples of one split.
#[derive(Clone, Debug)]
pub struct EvalSet {
    /// Samples, sorted by length as the reference.
    pub clips: Vec<EvalClip>,
    /// `(clip id, reason)` of clips that gave no sample.
    pub skipped: Vec<(String, String)>,
}

fn is_enhanced(text: &str) -> bool {
    text.contains(SENTENCE_OPENING.trim_end())
}

/// Original lines, each with the enhanced line that extends it. A clip whose lines are all
/// enhanced keeps them as its captions (a dataset enhanced without its original lines).
pub fn pair_captions(captions: Vec<Caption>) -> Vec<EvalCaption> {
    let (enhanced, original): (Vec<Caption>, Vec<Caption>) =
        captions.into_iter().partition(|c| is_enhanced(&c.text));
    if original.is_empty() {
        return enhanced
            .into_iter()
            .map(|c| EvalCaption {
                text: c.text,
                tokens: c.tokens,
                enhanced: None,
            })
            .collect();
    }
    original
        .into_iter()
        .map(|c| {
            let stem = c.text.trim();
            let partner = enhanced
                .iter()
                .find(|e| e.text.starts_with(stem))
                .map(|e| e.text.clone());
            EvalCaption {
                text: c.text,
                tokens: c.tokens,
                enhanced: partner,
            }
        })
        .collect()
}

impl EvalSet {
    /// Reads `split` of the dataset at `dir` (263 features).
    pub fn load(dir: &Path, split: Split, options: &EvalSetOptions) -> Result<Self, EvalError> {
        let dataset = Dataset::open(dir)?;
        let training = dataset.training_set(split, FeatureSet::Hml263, &options.filter)?;
        let mut clips: Vec<EvalClip> = training
            .samples
            .into_iter()
            .filter(|s| {
                options.include_rotated || !ROTATED_SUFFIXES.iter().any(|r| s.clip_id.ends_with(r))
            })
            .map(|s| EvalClip {
                name: s.name,
                features: s.features,
                captions: pair_captions(s.captions),
            })
            .filter(|c| !c.captions.is_empty())
            .collect();
        if let Some(n) = options.max_clips {
            clips.truncate(n);
        }
        Ok(Self {
            clips,
            skipped: training.skipped,
        })
    }

    /// Whether any caption has an enhanced variant.
    pub fn has_enhanced_captions(&self) -> bool {
        self.clips
            .iter()
            .any(|c| c.captions.iter().any(|cap| cap.enhanced.is_some()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(text: &str) -> Caption {
        Caption::whole(text, vec![])
    }

    #[test]
    fn pairs_enhanced_lines_with_their_original() {
        let paired = pair_captions(vec![
            line("a person walks."),
            line("a person runs."),
            line("a person runs. During the process, the person moves to north."),
        ]);
        assert_eq!(paired.len(), 2);
        assert_eq!(paired[0].enhanced, None);
        assert_eq!(paired[0].prompt(true), "a person walks.");
        assert!(paired[1].prompt(true).ends_with("north."));
        assert_eq!(paired[1].prompt(false), "a person runs.");
    }

    #[test]
    fn all_enhanced_lines_stay_captions() {
        let paired = pair_captions(vec![line("x. During the process, the person looks up.")]);
        assert_eq!(paired.len(), 1);
        assert!(paired[0].enhanced.is_none());
    }
}
