//! Replication statistics (`final_evaluations.py::get_metric_statistics`): the mean over
//! replications and the 95% interval half-width `1.96·σ/√n` with the population σ (ddof = 0).

use super::MetricsError;
use serde::{Deserialize, Serialize};

/// z-value of a two-sided 95% normal interval, as the reference.
pub const CONFIDENCE_Z: f64 = 1.96;

/// Mean ± half-width of one metric over replications.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplicationStats {
    /// Mean over replications.
    pub mean: f64,
    /// `1.96·std(ddof=0)/√n`.
    pub conf_interval: f64,
}

impl ReplicationStats {
    /// Statistics of one scalar metric's replications.
    pub fn from_values(values: &[f64]) -> Result<Self, MetricsError> {
        if values.is_empty() {
            return Err(MetricsError::NoReplications);
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        Ok(Self {
            mean,
            conf_interval: CONFIDENCE_Z * var.sqrt() / n.sqrt(),
        })
    }

    /// Column-wise statistics of `(replications, k)` values (e.g. R-precision top-1/2/3).
    pub fn from_rows<const K: usize>(rows: &[[f64; K]]) -> Result<[Self; K], MetricsError> {
        let mut out = [Self {
            mean: 0.0,
            conf_interval: 0.0,
        }; K];
        for (k, slot) in out.iter_mut().enumerate() {
            let column: Vec<f64> = rows.iter().map(|r| r[k]).collect();
            *slot = Self::from_values(&column)?;
        }
        Ok(out)
    }
    /// Column-wise statistics of `(replications, k)` values with `k` known only at run time.
    ///
    /// # Errors
    /// No rows, or rows of differing lengths.
    pub fn from_matrix(rows: &[Vec<f64>]) -> Result<Vec<Self>, MetricsError> {
        let k = rows
            .first()
            .map(Vec::len)
            .ok_or(MetricsError::NoReplications)?;
        if rows.iter().any(|r| r.len() != k) {
            return Err(MetricsError::ShapeMismatch {
                what: "replication values".into(),
                len: rows.iter().map(Vec::len).sum(),
                rows: rows.len(),
                dim: k,
            });
        }
        (0..k)
            .map(|j| Self::from_values(&rows.iter().map(|r| r[j]).collect::<Vec<_>>()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_values_have_zero_interval() {
        let s = ReplicationStats::from_values(&[2.0; 5]).unwrap();
        assert_eq!(s.mean, 2.0);
        assert_eq!(s.conf_interval, 0.0);
        semboost_motion::assert_err!(
            ReplicationStats::from_values(&[]),
            Err(crate::metrics::MetricsError::NoReplications)
        );
    }
}
