//! The report of a `semboost eval` run in the layout of the paper's Table 1 (R-precision
//! top-1/2/3, FID, MM-Dist, Diversity, MultiModality; mean ± 95% interval over replications)
//! with Table 2's columns (TS, HOS, LFS) appended, as Markdown and JSON.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use semboost_motion::io::atomic_write_bytes;
use serde::{Deserialize, Serialize};

use super::effects::{effects_markdown, paper_effects};
use super::rows::{MetricRow, TABLE_HEADER};
use super::settings::ReportSettings;
use crate::error::EvalError;

/// A whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// How it was produced.
    pub settings: ReportSettings,
    /// Ground truth against a second draw of itself.
    pub real: MetricRow,
    /// Every evaluated model.
    pub models: Vec<MetricRow>,
}

impl EvalReport {
    /// The Markdown table (real row first, then the models) without the settings.
    pub fn markdown_table(&self) -> String {
        let mut out = String::new();
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let header: Vec<String> = TABLE_HEADER.iter().map(|s| s.to_string()).collect();
        out.push_str(&line(&header));
        out.push_str(&line(&vec!["---".to_string(); TABLE_HEADER.len()]));
        for row in std::iter::once(&self.real).chain(&self.models) {
            out.push_str(&line(&row.cells()));
        }
        out
    }

    /// The whole Markdown report: title, table, settings.
    pub fn to_markdown(&self) -> String {
        let s = &self.settings;
        let mut out = String::from("# Evaluation report\n\n");
        out.push_str(&self.markdown_table());
        let _ = write!(
            out,
            "\nMean ± 95% interval (1.96·σ/√n) over {} replication(s). TS/HOS/LFS: mean per-clip \
             cosine similarity of status histograms between each generated motion and its real \
             crop (paper Table 2).\n\n",
            s.replications
        );
        let mm = s.multimodality.map_or_else(
            || "not computed".to_string(),
            |m| format!("{} texts × {} generations", m.texts, m.repeats),
        );
        for (key, value) in [
            (
                "dataset",
                format!("{} ({} split, {} samples)", s.dataset, s.split, s.clips),
            ),
            ("evaluator", s.evaluator.clone()),
            ("generation", s.generation.clone()),
            (
                "crops",
                format!("multiples of 4 frames, at most {} frames", s.window),
            ),
            (
                "protocol",
                format!(
                    "R-precision over batches of {}, Diversity over {} pairs, MultiModality {}",
                    s.r_precision_batch, s.diversity_times, mm
                ),
            ),
            ("seed", s.seed.to_string()),
        ] {
            let _ = writeln!(out, "- {key}: {value}");
        }
        let retries: Vec<String> = std::iter::once(&self.real)
            .chain(&self.models)
            .filter(|r| r.fid_eps_retries > 0)
            .map(|r| format!("{} ({}×)", r.name, r.fid_eps_retries))
            .collect();
        if !retries.is_empty() {
            let _ = writeln!(
                out,
                "- FID used the singular-covariance ε retry for: {}",
                retries.join(", ")
            );
        }
        let checks = paper_effects(&self.models);
        if !checks.is_empty() {
            out.push_str("\n## The paper's claims in these numbers\n\n");
            out.push_str(&effects_markdown(&checks));
        }
        out
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("report serialises")
    }

    /// Writes `<stem>.md` and `<stem>.json` (each atomically); returns both paths.
    pub fn write(&self, stem: &Path) -> Result<(PathBuf, PathBuf), EvalError> {
        let md = stem.with_extension("md");
        let json = stem.with_extension("json");
        if let Some(parent) = stem.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| EvalError::io(parent, e))?;
        }
        atomic_write_bytes(&md, self.to_markdown().as_bytes())
            .map_err(|e| EvalError::io(&md, e))?;
        atomic_write_bytes(&json, self.to_json().as_bytes())
            .map_err(|e| EvalError::io(&json, e))?;
        Ok((md, json))
    }

    /// Reads a report written by [`EvalReport::write`].
    pub fn read_json(path: &Path) -> Result<Self, EvalError> {
        let bytes = std::fs::read(path).map_err(|e| EvalError::io(path, e))?;
        serde_json::from_slice(&bytes).map_err(|e| {
            EvalError::Config(format!("{}: not an evaluation report: {e}", path.display()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::ReplicationStats;

    fn stat(mean: f64) -> ReplicationStats {
        ReplicationStats {
            mean,
            conf_interval: 0.01,
        }
    }

    fn metric_row(name: &str, base: f64) -> MetricRow {
        MetricRow {
            name: name.into(),
            arch: None,
            captions: None,
            r_precision: [stat(base), stat(base + 0.1), stat(base + 0.2)],
            fid: stat(1.5),
            mm_dist: stat(3.0),
            diversity: stat(9.0),
            multimodality: None,
            ts: stat(0.9),
            hos: stat(0.8),
            lfs: stat(0.7),
            ts_pooled: stat(0.95),
            hos_pooled: stat(0.85),
            lfs_pooled: stat(0.75),
            fid_eps_retries: 0,
        }
    }

    fn report() -> EvalReport {
        let mut camd = metric_row("camd", 0.4);
        camd.multimodality = Some(stat(2.5));
        EvalReport {
            settings: ReportSettings {
                replications: 3,
                ..ReportSettings::default()
            },
            real: metric_row("Real motion", 0.5),
            models: vec![camd],
        }
    }

    #[test]
    fn table_has_the_paper_columns_in_order() {
        let md = report().markdown_table();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4, "{md}");
        assert_eq!(
            lines[0],
            "| Method | R-Precision Top-1 ↑ | Top-2 ↑ | Top-3 ↑ | FID ↓ | MM-Dist ↓ | Diversity → \
             | MultiModality ↑ | TS ↑ | HOS ↑ | LFS ↑ |"
        );
        let real: Vec<&str> = lines[2].split(" | ").collect();
        assert_eq!(real[0], "| Real motion");
        assert_eq!(real[1], "0.500 ± 0.010");
        assert_eq!(real[3], "0.700 ± 0.010");
        assert_eq!(real[7], "–", "the real row has no MultiModality");
        let camd: Vec<&str> = lines[3].split(" | ").collect();
        assert_eq!(camd[7], "2.500 ± 0.010");
        assert_eq!(camd[10], "0.700 ± 0.010 |");
    }

    #[test]
    fn json_round_trips_and_markdown_names_the_replications() {
        let dir = tempfile::tempdir().unwrap();
        let (md, json) = report().write(&dir.path().join("r")).unwrap();
        assert_eq!(EvalReport::read_json(&json).unwrap(), report());
        let text = std::fs::read_to_string(md).unwrap();
        assert!(text.contains("over 3 replication(s)"), "{text}");
        semboost_motion::assert_err!(
            EvalReport::read_json(&dir.path().join("missing.json")),
            Err(EvalError::Io { .. })
        );
    }
}
