//! Diversity and MultiModality (`utils/metrics.py::calculate_diversity`,
//! `calculate_multimodality`).
//!
//! Diversity is the mean distance between `times` random pairs of generated motions;
//! MultiModality the mean distance between `times` random pairs of generations of the same
//! text (one index pair set shared by all texts, as the reference). The reference draws
//! `np.random.choice(n, times, replace=False)` twice; [`PairIndices::sample`] does the same
//! with a seeded ChaCha generator, and explicit indices reproduce a reference run exactly.

use super::{Embeddings, MetricsError, RepeatedEmbeddings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Pairs drawn for Diversity in the T2M protocol.
pub const DIVERSITY_TIMES: usize = 300;
/// Pairs drawn per text for MultiModality.
pub const MM_TIMES: usize = 10;
/// Generations per text for MultiModality.
pub const MM_REPEATS: usize = 30;

/// Two index arrays of equal length, the first and second member of each pair.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairIndices {
    /// First members.
    pub first: Vec<usize>,
    /// Second members.
    pub second: Vec<usize>,
}

impl PairIndices {
    /// Draws `times` indices without replacement from `0..n`, twice (independently).
    ///
    /// # Errors
    /// When `n <= times` (the reference asserts `n > times`).
    pub fn sample(n: usize, times: usize, seed: u64, what: &str) -> Result<Self, MetricsError> {
        if n <= times {
            return Err(MetricsError::TooFewSamples {
                what: what.to_string(),
                have: n,
                need: times + 1,
                why: "pairs are drawn without replacement and the reference asserts n > times",
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let first = rand::seq::index::sample(&mut rng, n, times).into_vec();
        let second = rand::seq::index::sample(&mut rng, n, times).into_vec();
        Ok(Self { first, second })
    }

    fn check(&self, len: usize, what: &str) -> Result<(), MetricsError> {
        if self.first.len() != self.second.len() {
            return Err(MetricsError::IndexLengthMismatch {
                what: what.to_string(),
                first: self.first.len(),
                second: self.second.len(),
            });
        }
        if self.first.is_empty() {
            return Err(MetricsError::TooFewSamples {
                what: what.to_string(),
                have: 0,
                need: 1,
                why: "at least one pair",
            });
        }
        match self.first.iter().chain(&self.second).find(|&&i| i >= len) {
            Some(&index) => Err(MetricsError::IndexOutOfRange {
                what: what.to_string(),
                index,
                len,
            }),
            None => Ok(()),
        }
    }
}

fn distance(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| {
            let d = f64::from(x) - f64::from(y);
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

/// Mean distance between `emb[first[i]]` and `emb[second[i]]`.
pub fn diversity(emb: &Embeddings, pairs: &PairIndices) -> Result<f64, MetricsError> {
    pairs.check(
        emb.rows(),
        &format!("diversity indices into {}", emb.name()),
    )?;
    let total: f64 = pairs
        .first
        .iter()
        .zip(&pairs.second)
        .map(|(&i, &j)| distance(emb.row(i), emb.row(j)))
        .sum();
    Ok(total / pairs.first.len() as f64)
}

/// Mean over texts and pairs of the distance between generations `first[i]` and `second[i]`.
pub fn multimodality(emb: &RepeatedEmbeddings, pairs: &PairIndices) -> Result<f64, MetricsError> {
    pairs.check(
        emb.repeats(),
        &format!("multimodality indices into {}", emb.name()),
    )?;
    if emb.texts() == 0 {
        return Err(MetricsError::TooFewSamples {
            what: emb.name().to_string(),
            have: 0,
            need: 1,
            why: "MultiModality needs at least one text",
        });
    }
    let mut total = 0.0;
    for t in 0..emb.texts() {
        for (&i, &j) in pairs.first.iter().zip(&pairs.second) {
            total += distance(emb.get(t, i), emb.get(t, j));
        }
    }
    Ok(total / (emb.texts() * pairs.first.len()) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_indices_are_distinct_and_seeded() {
        let a = PairIndices::sample(100, 30, 7, "x").unwrap();
        let b = PairIndices::sample(100, 30, 7, "x").unwrap();
        assert_eq!(a, b);
        let mut f = a.first.clone();
        f.sort_unstable();
        f.dedup();
        assert_eq!(f.len(), 30);
        semboost_motion::assert_err!(
            PairIndices::sample(30, 30, 7, "x"),
            Err(crate::metrics::MetricsError::TooFewSamples { .. })
        );
    }

    #[test]
    fn diversity_of_unit_spaced_points() {
        let e = Embeddings::new("e", 3, 1, vec![0.0, 1.0, 3.0]).unwrap();
        let p = PairIndices {
            first: vec![0, 1],
            second: vec![2, 0],
        };
        assert!((diversity(&e, &p).unwrap() - 2.0).abs() < 1e-12);
        let bad = PairIndices {
            first: vec![5],
            second: vec![0],
        };
        semboost_motion::assert_err!(
            diversity(&e, &bad),
            Err(crate::metrics::MetricsError::IndexOutOfRange { .. })
        );
    }
}
