//! Where a training batch's text condition comes from: precomputed embeddings, or a learned
//! encoder that is part of the model being trained (so its gradients flow).

use std::ops::Range;

use semboost_model::TextCondition;

/// Produces the text condition of a batch from the model being trained. Precomputed embeddings
/// (frozen CLIP) implement it by ignoring the model; a learned encoder that is part of `M`
/// encodes its tokens inside the step, so its gradients flow.
pub trait ConditionSource<M> {
    /// The condition for the batch, batch B.
    fn condition(&self, model: &M) -> TextCondition;

    /// The condition of the batch's samples `rows` only (one chunk of the batch-parallel step,
    /// [`crate::train::parallel`]); by default [`Self::condition`] cut to those rows.
    fn condition_rows(&self, model: &M, rows: Range<usize>) -> TextCondition {
        rows_of(self.condition(model), rows)
    }

    /// Whether chunks of the batch may be conditioned on separate threads with the same result:
    /// not when encoding draws from the backend's RNG (text dropout), whose draws would then
    /// interleave in whatever order the threads run.
    fn splits(&self, _model: &M) -> bool {
        true
    }
}

impl<M> ConditionSource<M> for TextCondition {
    fn condition(&self, _model: &M) -> TextCondition {
        self.clone()
    }

    fn condition_rows(&self, _model: &M, rows: Range<usize>) -> TextCondition {
        rows_of(self.clone(), rows)
    }
}

/// `rows` of `condition`; a condition with fewer samples than that is returned whole, so that
/// the loss reports the batch mismatch as an error ([`crate::loss::per_sample_loss`]) instead of
/// the cut panicking.
pub(crate) fn rows_of(condition: TextCondition, rows: Range<usize>) -> TextCondition {
    if rows.end <= condition.batch() {
        condition.rows(rows)
    } else {
        condition
    }
}
