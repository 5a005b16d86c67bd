//! TS / HOS / LFS (SemanticBoost paper Table 2): how closely the per-frame statuses of
//! generated motions follow those of the real motions — trajectory (TS), head orientation
//! (HOS) and left forearm (LFS).
//!
//! Each clip's statuses come from the very classifiers that write the enhanced captions
//! (`semboost_enhance::enhance`, no copy of any rule here). A clip becomes a status histogram
//! (relative frequencies, [`status_histogram`]); two histograms are compared by cosine
//! similarity. We report two aggregations:
//! - **paired** (the headline): mean over clips of cos(hist(real_i), hist(generated_i)), where
//!   generated_i was generated from real_i's caption — rewards following *that* caption;
//! - **pooled**: cos of the histograms of all frames of each set — the distribution match.

use semboost_enhance::{
    classify_head, classify_left_forearm, classify_trajectory, status_histogram, EnhanceError,
    Status,
};
use semboost_motion::skeleton::JOINTS;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Joint positions of one clip, `(T, 22)` points.
pub type ClipJoints = [[glam::Vec3; JOINTS]];

/// Why TS/HOS/LFS could not be computed.
#[derive(Debug, Error)]
pub enum StatusSimilarityError {
    /// The real and generated sets pair clip by clip but differ in size.
    #[error("{real} real clips but {generated} generated clips; they pair clip by clip")]
    CountMismatch {
        /// Real clips.
        real: usize,
        /// Generated clips.
        generated: usize,
    },
    /// No clips at all.
    #[error("no clips to compare")]
    Empty,
    /// A classifier rejected a clip.
    #[error("{set} clip {index}: {source}")]
    Classifier {
        /// `real` or `generated`.
        set: &'static str,
        /// Clip index.
        index: usize,
        /// The classifier's error.
        source: EnhanceError,
    },
}

/// Both aggregations of one status similarity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatusSimilarity {
    /// Mean per-pair cosine similarity (headline).
    pub paired: f64,
    /// Cosine similarity of the pooled histograms.
    pub pooled: f64,
}

/// TS, HOS and LFS of one generated set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TsHosLfs {
    /// Trajectory similarity.
    pub ts: StatusSimilarity,
    /// Head orientation similarity.
    pub hos: StatusSimilarity,
    /// Left forearm similarity.
    pub lfs: StatusSimilarity,
}

/// Cosine similarity of two histograms. Two empty (all-zero) histograms agree (1); an empty
/// one against a non-empty one does not (0) — a zero vector has no direction.
pub fn histogram_cosine(a: &[f32], b: &[f32]) -> f64 {
    let dot: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| f64::from(x) * f64::from(y))
        .sum();
    let na: f64 = a
        .iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        .sqrt();
    let nb: f64 = b
        .iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        .sqrt();
    match (na > 0.0, nb > 0.0) {
        (true, true) => dot / (na * nb),
        (false, false) => 1.0,
        _ => 0.0,
    }
}

/// Status similarity between paired sets of per-clip status sequences.
pub fn status_similarity<S: Status>(
    real: &[Vec<S>],
    generated: &[Vec<S>],
) -> Result<StatusSimilarity, StatusSimilarityError> {
    if real.len() != generated.len() {
        return Err(StatusSimilarityError::CountMismatch {
            real: real.len(),
            generated: generated.len(),
        });
    }
    if real.is_empty() {
        return Err(StatusSimilarityError::Empty);
    }
    let paired = real
        .iter()
        .zip(generated)
        .map(|(r, g)| histogram_cosine(&status_histogram(r), &status_histogram(g)))
        .sum::<f64>()
        / real.len() as f64;
    let pool = |set: &[Vec<S>]| status_histogram(&set.concat());
    Ok(StatusSimilarity {
        paired,
        pooled: histogram_cosine(&pool(real), &pool(generated)),
    })
}

fn classify_all<S>(
    clips: &[&ClipJoints],
    set: &'static str,
    classify: impl Fn(&ClipJoints) -> Result<Vec<S>, EnhanceError>,
) -> Result<Vec<Vec<S>>, StatusSimilarityError> {
    clips
        .iter()
        .enumerate()
        .map(|(index, clip)| {
            classify(clip).map_err(|source| StatusSimilarityError::Classifier {
                set,
                index,
                source,
            })
        })
        .collect()
}

fn similarity_of<S: Status>(
    real: &[&ClipJoints],
    generated: &[&ClipJoints],
    classify: impl Fn(&ClipJoints) -> Result<Vec<S>, EnhanceError> + Copy,
) -> Result<StatusSimilarity, StatusSimilarityError> {
    status_similarity(
        &classify_all(real, "real", classify)?,
        &classify_all(generated, "generated", classify)?,
    )
}

/// TS, HOS and LFS of generated joint clips against their real counterparts (clip i of each
/// shares a caption). Heads are classified from positions (generated motions carry no joint
/// rotations), with enhance's default rest direction.
pub fn ts_hos_lfs(
    real: &[&ClipJoints],
    generated: &[&ClipJoints],
) -> Result<TsHosLfs, StatusSimilarityError> {
    Ok(TsHosLfs {
        ts: similarity_of(real, generated, classify_trajectory)?,
        hos: similarity_of(real, generated, |j| classify_head(j, None))?,
        lfs: similarity_of(real, generated, classify_left_forearm)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use semboost_enhance::TrajectoryStatus;

    #[test]
    fn cosine_edge_cases() {
        assert!((histogram_cosine(&[1.0, 0.0], &[1.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!(histogram_cosine(&[1.0, 0.0], &[0.0, 1.0]).abs() < 1e-12);
        assert_eq!(histogram_cosine(&[0.0, 0.0], &[0.0, 0.0]), 1.0);
        assert_eq!(histogram_cosine(&[0.0, 0.0], &[0.5, 0.5]), 0.0);
    }

    #[test]
    fn different_status_sets_score_their_hand_computed_cosines() {
        let [a, b, c] = [0, 1, 2].map(|i| TrajectoryStatus::from_index(i).unwrap());
        let real = vec![vec![a, a, b], vec![c]];
        let generated = vec![vec![a, b, b], vec![a]];
        let sim = status_similarity(&real, &generated).unwrap();
        // Clip 0: (2, 1, 0)/3 vs (1, 2, 0)/3 → 4/5; clip 1: c vs a → 0; paired = mean = 0.4.
        // Pooled: (2, 1, 1)/4 vs (2, 2, 0)/4 → 6/√48. Histograms are f32 frequencies (1/3 is
        // rounded), so the cosines are exact to ~1e-7.
        assert!((sim.paired - 0.4).abs() < 1e-6, "{}", sim.paired);
        assert!(
            (sim.pooled - 6.0 / 48f64.sqrt()).abs() < 1e-6,
            "{}",
            sim.pooled
        );
        // Pairing matters: the same clips paired the other way round score differently.
        let swapped = vec![generated[1].clone(), generated[0].clone()];
        let sim_swapped = status_similarity(&real, &swapped).unwrap();
        // (2, 1, 0) vs (1, 0, 0) → 2/√5, c vs (1, 2, 0) → 0.
        assert!((sim_swapped.paired - (2.0 / 5f64.sqrt() + 0.0) / 2.0).abs() < 1e-6);
        assert_eq!(sim_swapped.pooled, sim.pooled);
    }

    #[test]
    fn identical_status_sets_score_one() {
        let s: Vec<TrajectoryStatus> = (0..TrajectoryStatus::COUNT)
            .filter_map(TrajectoryStatus::from_index)
            .collect();
        let set = vec![s.clone(), s[..1].to_vec()];
        let sim = status_similarity(&set, &set).unwrap();
        assert!((sim.paired - 1.0).abs() < 1e-9 && (sim.pooled - 1.0).abs() < 1e-9);
        semboost_motion::assert_err!(
            status_similarity(&set, &set[..1]),
            Err(StatusSimilarityError::CountMismatch { .. })
        );
    }
}
