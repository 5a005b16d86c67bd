//! Feature statistics `Mean.npy` / `Std.npy` as HumanML3D's `cal_mean_variance` computes them:
//! per-dimension mean, and per-dimension std replaced by the mean std of its feature block (so
//! that every dimension of a block is scaled alike).

use std::ops::Range;

use crate::features::Features;
use crate::features::{layout_263, layout_269, FEATURE_DIM_263, FEATURE_DIM_269};

/// Per-dimension normalisation statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureStats {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl FeatureStats {
    /// Statistics over every row of `clips` (all of width `dim`), std averaged per block when
    /// `dim` is 263 or 269; other widths keep the plain per-dimension std. `None` when there
    /// are no rows or widths differ.
    pub fn from_clips<'a>(clips: impl IntoIterator<Item = &'a Features>) -> Option<Self> {
        let mut dim = None;
        let mut count = 0usize;
        let mut sum: Vec<f64> = Vec::new();
        let mut sum_sq: Vec<f64> = Vec::new();
        for clip in clips {
            if *dim.get_or_insert(clip.dim) != clip.dim {
                return None;
            }
            if sum.is_empty() {
                sum = vec![0.0; clip.dim];
                sum_sq = vec![0.0; clip.dim];
            }
            for row in clip.rows() {
                for ((s, q), &v) in sum.iter_mut().zip(sum_sq.iter_mut()).zip(row) {
                    *s += v as f64;
                    *q += (v as f64) * (v as f64);
                }
                count += 1;
            }
        }
        if count == 0 {
            return None;
        }
        let n = count as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let mut std: Vec<f64> = sum_sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| (q / n - m * m).max(0.0).sqrt())
            .collect();
        for block in blocks_for(std.len()) {
            let avg = std[block.clone()].iter().sum::<f64>() / block.len() as f64;
            std[block].iter_mut().for_each(|s| *s = avg);
        }
        Some(Self {
            mean: mean.into_iter().map(|v| v as f32).collect(),
            std: std.into_iter().map(|v| v as f32).collect(),
        })
    }

    /// The first unusable column, in words: a non-finite mean, or a std that is not a positive
    /// finite number (a std of 0 makes normalising divide by zero and sampling a frozen pose).
    pub fn problem(&self) -> Option<String> {
        if self.mean.len() != self.std.len() {
            return Some(format!(
                "{} means but {} standard deviations",
                self.mean.len(),
                self.std.len()
            ));
        }
        if let Some(k) = self.mean.iter().position(|m| !m.is_finite()) {
            return Some(format!("mean of feature {k} is {}", self.mean[k]));
        }
        let k = self.std.iter().position(|s| !(s.is_finite() && *s > 0.0))?;
        Some(format!(
            "std of feature {k} is {}; every feature needs a positive finite std",
            self.std[k]
        ))
    }

    /// `(x − mean) / std` in place, row by row.
    pub fn normalize(&self, features: &mut Features) {
        let dim = self.mean.len();
        for row in features.data.chunks_exact_mut(dim) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = (*v - m) / s;
            }
        }
    }

    /// `x · std + mean` in place.
    pub fn denormalize(&self, features: &mut Features) {
        let dim = self.mean.len();
        for row in features.data.chunks_exact_mut(dim) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *v = *v * s + m;
            }
        }
    }
}

fn blocks_for(dim: usize) -> Vec<Range<usize>> {
    match dim {
        FEATURE_DIM_263 => layout_263::BLOCKS.to_vec(),
        FEATURE_DIM_269 => layout_269::BLOCKS.to_vec(),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_or_non_finite_std_is_a_problem() {
        let stats = |mean: Vec<f32>, std: Vec<f32>| FeatureStats { mean, std };
        assert_eq!(stats(vec![0.0, 1.0], vec![1.0, 0.5]).problem(), None);
        assert!(stats(vec![0.0, 1.0], vec![1.0, 0.0])
            .problem()
            .unwrap()
            .starts_with("std of feature 1 is 0"));
        assert!(stats(vec![f32::NAN, 1.0], vec![1.0, 1.0])
            .problem()
            .unwrap()
            .starts_with("mean of feature 0"));
        assert!(stats(vec![0.0], vec![-1.0]).problem().is_some());
        assert!(stats(vec![0.0], vec![1.0, 2.0]).problem().is_some());
    }

    #[test]
    fn block_std_is_averaged() {
        let mut a = Features::zeros(2, FEATURE_DIM_263);
        a.row_mut(0)[1] = 1.0;
        a.row_mut(1)[1] = -1.0;
        let stats = FeatureStats::from_clips([&a]).unwrap();
        // dims 1..3 form one block: per-dim stds 1 and 0 average to 0.5.
        assert!((stats.std[1] - 0.5).abs() < 1e-6 && (stats.std[2] - 0.5).abs() < 1e-6);
        assert_eq!(stats.mean[1], 0.0);
    }
}
