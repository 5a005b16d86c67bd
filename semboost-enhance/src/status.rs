//! The common shape of every per-frame status: a small closed set of values with a stable index
//! and a stable label, so that the evaluation crate can build status histograms (TS / HOS / LFS,
//! paper Table 2) from the very rules that write the captions.

use std::fmt::Debug;

/// A per-frame status of one body part (paper §3.1, the translator's vocabulary).
///
/// `index()` is dense in `0..COUNT` and `from_index(index())` gives the value back; both and
/// `label()` are part of the public API and never change between releases.
pub trait Status: Copy + Eq + Debug {
    /// Number of distinct statuses.
    const COUNT: usize;
    /// Dense index in `0..COUNT`.
    fn index(self) -> usize;
    /// The value with this index, `None` outside `0..COUNT`.
    fn from_index(index: usize) -> Option<Self>;
    /// The words this status stands for in a caption.
    fn label(self) -> &'static str;
}

/// Relative frequency of every status (length `S::COUNT`, sums to 1 unless `statuses` is empty,
/// in which case it is all zeros). TS / HOS / LFS compare these by cosine similarity.
pub fn status_histogram<S: Status>(statuses: &[S]) -> Vec<f32> {
    let mut histogram = vec![0.0; S::COUNT];
    for status in statuses {
        histogram[status.index()] += 1.0;
    }
    if !statuses.is_empty() {
        let n = statuses.len() as f32;
        histogram.iter_mut().for_each(|h| *h /= n);
    }
    histogram
}

/// Checks the `Status` contract (dense index, round trip, distinct labels) for one type.
#[cfg(test)]
pub(crate) fn assert_status_contract<S: Status>() {
    let mut labels = std::collections::HashSet::new();
    for i in 0..S::COUNT {
        let status = S::from_index(i).expect("every index below COUNT has a status");
        assert_eq!(status.index(), i);
        assert!(
            labels.insert(status.label()),
            "duplicate label {}",
            status.label()
        );
    }
    assert!(S::from_index(S::COUNT).is_none());
}
