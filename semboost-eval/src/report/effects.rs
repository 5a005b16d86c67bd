//! The paper's two claims, checked row against row in a report: Semantic Enhancement's
//! captions make generated motions follow the described statuses more closely (Table 2: TS,
//! HOS, LFS rise from original to enhanced captions), and CAMD beats the MDM baseline
//! (Table 1: lower FID and MM-Dist, higher R-precision). A difference counts as *clear* when
//! the two 95% intervals do not overlap.

use serde::{Deserialize, Serialize};

use super::rows::MetricRow;
use crate::metrics::ReplicationStats;

/// One comparison of one metric between two rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EffectCheck {
    /// Which claim (`enhanced captions` / `CAMD vs MDM`).
    pub claim: String,
    /// The metric.
    pub metric: String,
    /// Baseline row.
    pub baseline: String,
    /// Candidate row.
    pub candidate: String,
    /// Baseline mean.
    pub baseline_value: f64,
    /// Candidate mean.
    pub candidate_value: f64,
    /// Whether the candidate is better in the paper's direction.
    pub improves: bool,
    /// Whether the intervals are disjoint.
    pub clear: bool,
}

fn check(
    claim: &str,
    metric: &str,
    higher_is_better: bool,
    base: (&MetricRow, &ReplicationStats),
    cand: (&MetricRow, &ReplicationStats),
) -> EffectCheck {
    let (b, c) = (base.1, cand.1);
    let improves = if higher_is_better {
        c.mean > b.mean
    } else {
        c.mean < b.mean
    };
    EffectCheck {
        claim: claim.to_string(),
        metric: metric.to_string(),
        baseline: base.0.name.clone(),
        candidate: cand.0.name.clone(),
        baseline_value: b.mean,
        candidate_value: c.mean,
        improves,
        clear: (c.mean - b.mean).abs() > b.conf_interval + c.conf_interval,
    }
}

fn find<'a>(models: &'a [MetricRow], arch: &str, captions: &str) -> Option<&'a MetricRow> {
    models
        .iter()
        .find(|r| r.arch.as_deref() == Some(arch) && r.captions.as_deref() == Some(captions))
}

/// Every comparison the report's model rows allow (rows need `arch` and `captions`).
pub fn paper_effects(models: &[MetricRow]) -> Vec<EffectCheck> {
    let mut out = Vec::new();
    let mut archs: Vec<&str> = models.iter().filter_map(|r| r.arch.as_deref()).collect();
    archs.dedup();
    for arch in archs {
        if let (Some(o), Some(e)) = (
            find(models, arch, "original"),
            find(models, arch, "enhanced"),
        ) {
            for (metric, f) in [
                (
                    "TS",
                    (|r: &MetricRow| r.ts) as fn(&MetricRow) -> ReplicationStats,
                ),
                ("HOS", |r: &MetricRow| r.hos),
                ("LFS", |r: &MetricRow| r.lfs),
            ] {
                out.push(check(
                    "enhanced captions",
                    metric,
                    true,
                    (o, &f(o)),
                    (e, &f(e)),
                ));
            }
        }
    }
    for captions in ["original", "enhanced"] {
        if let (Some(m), Some(c)) = (
            find(models, "mdm", captions),
            find(models, "camd", captions),
        ) {
            out.push(check("CAMD vs MDM", "FID", false, (m, &m.fid), (c, &c.fid)));
            out.push(check(
                "CAMD vs MDM",
                "R-Precision Top-3",
                true,
                (m, &m.r_precision[2]),
                (c, &c.r_precision[2]),
            ));
            out.push(check(
                "CAMD vs MDM",
                "MM-Dist",
                false,
                (m, &m.mm_dist),
                (c, &c.mm_dist),
            ));
        }
    }
    out
}

/// What a set of checks says about one claim.
fn verdict(checks: &[&EffectCheck]) -> &'static str {
    let better = checks.iter().filter(|c| c.improves).count();
    let clear_better = checks.iter().filter(|c| c.improves && c.clear).count();
    let clear_worse = checks.iter().filter(|c| !c.improves && c.clear).count();
    if 3 * better >= 2 * checks.len() && clear_better > clear_worse {
        "appears"
    } else if 3 * better <= checks.len() || clear_worse > clear_better {
        "does not appear"
    } else {
        "is mixed"
    }
}

/// A Markdown section listing every check, grouped by claim, with a one-line verdict each
/// (the effect *appears* when ≥ ⅔ of the comparisons go the paper's way and more of them are
/// clear wins than clear losses; it *does not appear* when ≤ ⅓ do or clear losses dominate).
pub fn effects_markdown(checks: &[EffectCheck]) -> String {
    let mut out = String::new();
    let mut claims: Vec<&str> = checks.iter().map(|c| c.claim.as_str()).collect();
    claims.dedup();
    for claim in claims {
        let group: Vec<&EffectCheck> = checks.iter().filter(|c| c.claim == claim).collect();
        let better = group.iter().filter(|c| c.improves).count();
        let clear = group.iter().filter(|c| c.improves && c.clear).count();
        out.push_str(&format!(
            "- **{claim}**: the paper's direction in {better} of {} comparisons ({clear} with disjoint 95% intervals) — the effect {}.\n",
            group.len(),
            verdict(&group)
        ));
        for c in group {
            out.push_str(&format!(
                "  - {}: {} {:.3} → {} {:.3} ({}{})\n",
                c.metric,
                c.baseline,
                c.baseline_value,
                c.candidate,
                c.candidate_value,
                if c.improves { "better" } else { "not better" },
                if c.clear { ", clear" } else { "" }
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(mean: f64) -> ReplicationStats {
        ReplicationStats {
            mean,
            conf_interval: 0.01,
        }
    }

    fn row(arch: &str, captions: &str, ts: f64, fid: f64) -> MetricRow {
        MetricRow {
            name: format!("{arch}_{captions}"),
            arch: Some(arch.into()),
            captions: Some(captions.into()),
            r_precision: [s(0.1), s(0.2), s(0.3)],
            fid: s(fid),
            mm_dist: s(3.0),
            diversity: s(9.0),
            multimodality: None,
            ts: s(ts),
            hos: s(0.5),
            lfs: s(0.5),
            ts_pooled: s(ts),
            hos_pooled: s(0.5),
            lfs_pooled: s(0.5),
            fid_eps_retries: 0,
        }
    }

    #[test]
    fn compares_caption_pools_and_architectures() {
        let models = vec![
            row("mdm", "original", 0.6, 2.0),
            row("mdm", "enhanced", 0.7, 2.0),
            row("camd", "original", 0.6, 1.0),
        ];
        let checks = paper_effects(&models);
        // mdm: TS/HOS/LFS; original captions: FID/R-prec/MM-Dist.
        assert_eq!(checks.len(), 6);
        let ts = &checks[0];
        assert!(ts.improves && ts.clear && ts.metric == "TS");
        assert!(!checks[1].improves && !checks[1].clear, "equal HOS");
        let fid = checks.iter().find(|c| c.metric == "FID").unwrap();
        assert!(fid.improves && fid.clear);
        let md = effects_markdown(&checks);
        assert!(
            md.contains("**enhanced captions**: the paper's direction in 1 of 3"),
            "{md}"
        );
        assert!(md.contains("**CAMD vs MDM**"), "{md}");
    }
}
