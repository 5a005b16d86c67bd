//! One row of the Tables 1–2 layout: a model (or the real motions) with every metric, and its
//! cells as the Markdown table prints them.

use serde::{Deserialize, Serialize};

use crate::metrics::ReplicationStats;

/// One row: a model (or the real motions) with every metric.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricRow {
    /// Row label.
    pub name: String,
    /// Architecture, when known.
    pub arch: Option<String>,
    /// Training captions, when known.
    pub captions: Option<String>,
    /// R-precision top-1/2/3.
    pub r_precision: [ReplicationStats; 3],
    /// FID.
    pub fid: ReplicationStats,
    /// MM-Dist.
    pub mm_dist: ReplicationStats,
    /// Diversity.
    pub diversity: ReplicationStats,
    /// MultiModality (models only, when asked for).
    pub multimodality: Option<ReplicationStats>,
    /// Trajectory similarity (paired).
    pub ts: ReplicationStats,
    /// Head orientation similarity (paired).
    pub hos: ReplicationStats,
    /// Left forearm similarity (paired).
    pub lfs: ReplicationStats,
    /// TS of the pooled histograms.
    pub ts_pooled: ReplicationStats,
    /// HOS of the pooled histograms.
    pub hos_pooled: ReplicationStats,
    /// LFS of the pooled histograms.
    pub lfs_pooled: ReplicationStats,
    /// Replications whose FID needed the singular-covariance ε retry.
    pub fid_eps_retries: usize,
}

/// `0.512 ± 0.004` with `digits` decimals.
pub fn format_stat(s: &ReplicationStats, digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, s.mean, digits, s.conf_interval)
}

/// Column headers of the combined Table 1 + Table 2 layout.
pub const TABLE_HEADER: [&str; 11] = [
    "Method",
    "R-Precision Top-1 ↑",
    "Top-2 ↑",
    "Top-3 ↑",
    "FID ↓",
    "MM-Dist ↓",
    "Diversity →",
    "MultiModality ↑",
    "TS ↑",
    "HOS ↑",
    "LFS ↑",
];

impl MetricRow {
    /// The row's cells in [`TABLE_HEADER`] order.
    pub fn cells(&self) -> Vec<String> {
        let mut cells = vec![self.name.clone()];
        cells.extend(self.r_precision.iter().map(|s| format_stat(s, 3)));
        cells.push(format_stat(&self.fid, 3));
        cells.push(format_stat(&self.mm_dist, 3));
        cells.push(format_stat(&self.diversity, 3));
        cells.push(
            self.multimodality
                .as_ref()
                .map_or_else(|| "–".to_string(), |s| format_stat(s, 3)),
        );
        for s in [&self.ts, &self.hos, &self.lfs] {
            cells.push(format_stat(s, 3));
        }
        cells
    }
}
