//! Golden tests of the T2M metrics against `testdata/reference/humanml3d/metrics_64d.json` and
//! `replication_stats.json` (tolerances from that directory's README). Shapes are read from the
//! files, never assumed.

use semboost_eval::metrics::{
    diversity, euclidean_distance_matrix, evaluate_t2m, fid, matching_score, multimodality,
    Embeddings, PairIndices, RepeatedEmbeddings, ReplicationStats, T2mInputs, T2mOptions,
};
use serde_json::Value;

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/reference/humanml3d/"
);
/// README: MM-Dist, Diversity and MultiModality 1e-5 relative.
const REL_TOL: f64 = 1e-5;
/// README: FID 1e-6 relative against the float64-activation FID.
const FID_REL_TOL: f64 = 1e-6;
/// README: FID 1e-4 absolute against the float32 reference.
const FID_ABS_TOL_F32: f64 = 1e-4;
/// README: replication statistics 1e-12 relative.
const STATS_REL_TOL: f64 = 1e-12;

fn load(name: &str) -> Value {
    let path = format!("{REFERENCE}{name}");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect()
}

fn matrix(name: &str, v: &Value) -> Embeddings {
    let rows: Vec<Vec<f32>> = v.as_array().expect("rows").iter().map(f32s).collect();
    Embeddings::from_rows(name, &rows).expect("valid embeddings")
}

fn repeated(name: &str, v: &Value) -> RepeatedEmbeddings {
    let texts = v.as_array().expect("texts");
    let repeats = texts[0].as_array().expect("repeats").len();
    let dim = texts[0][0].as_array().expect("dim").len();
    let data: Vec<f32> = texts
        .iter()
        .flat_map(|t| t.as_array().unwrap().iter().flat_map(f32s))
        .collect();
    RepeatedEmbeddings::new(name, texts.len(), repeats, dim, data).expect("valid mm")
}

fn indices(v: &Value) -> Vec<usize> {
    v.as_array()
        .expect("indices")
        .iter()
        .map(|x| x.as_u64().expect("index") as usize)
        .collect()
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let err = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
    assert!(
        err <= tol,
        "{what}: got {got}, want {want} (rel err {err:e})"
    );
}

struct Case {
    gt: Embeddings,
    text: Embeddings,
    motion: Embeddings,
    mm: RepeatedEmbeddings,
    expected: Value,
}

fn case() -> Case {
    let doc = load("metrics_64d.json");
    let inputs = &doc["inputs"];
    Case {
        gt: matrix("gt_motion_emb", &inputs["gt_motion_emb"]),
        text: matrix("gen_text_emb", &inputs["gen_text_emb"]),
        motion: matrix("gen_motion_emb", &inputs["gen_motion_emb"]),
        mm: repeated("mm_motion_emb", &inputs["mm_motion_emb"]),
        expected: doc["expected"].clone(),
    }
}

fn batch_size(e: &Value) -> usize {
    e["batch_size"].as_u64().expect("batch_size") as usize
}

#[test]
fn r_precision_and_mm_dist_match_reference() {
    let c = case();
    let e = &c.expected;
    let r = matching_score(&c.text, &c.motion, batch_size(e)).unwrap();
    assert_eq!(
        r.n_used as u64,
        e["n_used_for_matching_fid_diversity"].as_u64().unwrap()
    );
    let want_counts = indices(&e["top_k_counts"]);
    assert_eq!(r.top_k_counts.to_vec(), want_counts);
    for (k, want) in e["R_precision_top123"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        assert_rel(
            r.r_precision[k],
            want.as_f64().unwrap(),
            1e-15,
            "R-precision",
        );
    }
    for (got, want) in r.per_batch.iter().zip(e["per_batch"].as_array().unwrap()) {
        assert_eq!(got.top_k_counts.to_vec(), indices(&want["top_k_counts"]));
        assert_rel(
            got.trace,
            want["trace"].as_f64().unwrap(),
            REL_TOL,
            "batch trace",
        );
    }
    assert_eq!(r.per_batch.len(), e["per_batch"].as_array().unwrap().len());
    assert_rel(
        r.matching_score,
        e["matching_score_MM_Dist"].as_f64().unwrap(),
        REL_TOL,
        "MM-Dist",
    );
}

#[test]
fn fid_matches_reference() {
    let c = case();
    let e = &c.expected;
    let n_used = e["n_used_for_matching_fid_diversity"].as_u64().unwrap() as usize;
    let r = fid(&c.gt, &c.motion.head(n_used)).unwrap();
    assert!(!r.eps_retry);
    assert_rel(
        r.fid,
        e["FID_float64_activations"].as_f64().unwrap(),
        FID_REL_TOL,
        "FID",
    );
    let f32_ref = e["FID_reference_float32_activations"].as_f64().unwrap();
    assert!(
        (r.fid - f32_ref).abs() <= FID_ABS_TOL_F32,
        "FID {} vs {f32_ref}",
        r.fid
    );
    let itself = fid(&c.gt, &c.gt).unwrap();
    let want_itself = e["FID_gt_vs_itself"].as_f64().unwrap();
    assert!(
        itself.fid.abs() <= want_itself.abs().max(1e-9),
        "FID(gt, gt) = {}",
        itself.fid
    );
}

#[test]
fn diversity_and_multimodality_match_reference() {
    let c = case();
    let e = &c.expected;
    let n_used = e["n_used_for_matching_fid_diversity"].as_u64().unwrap() as usize;
    let div_pairs = PairIndices {
        first: indices(&e["diversity_first_indices"]),
        second: indices(&e["diversity_second_indices"]),
    };
    let d = diversity(&c.motion.head(n_used), &div_pairs).unwrap();
    assert_rel(d, e["diversity"].as_f64().unwrap(), REL_TOL, "Diversity");
    let mm_pairs = PairIndices {
        first: indices(&e["mm_first_indices"]),
        second: indices(&e["mm_second_indices"]),
    };
    let mm = multimodality(&c.mm, &mm_pairs).unwrap();
    assert_rel(
        mm,
        e["multimodality"].as_f64().unwrap(),
        REL_TOL,
        "MultiModality",
    );
}

#[test]
fn full_replication_matches_reference() {
    let c = case();
    let e = &c.expected;
    let options = T2mOptions {
        batch_size: batch_size(e),
        diversity_indices: Some(PairIndices {
            first: indices(&e["diversity_first_indices"]),
            second: indices(&e["diversity_second_indices"]),
        }),
        mm_indices: Some(PairIndices {
            first: indices(&e["mm_first_indices"]),
            second: indices(&e["mm_second_indices"]),
        }),
        ..T2mOptions::default()
    };
    let inputs = T2mInputs {
        gt_motion: &c.gt,
        gen_text: &c.text,
        gen_motion: &c.motion,
        mm_motion: Some(&c.mm),
    };
    let m = evaluate_t2m(inputs, &options).unwrap();
    assert_rel(
        m.fid.fid,
        e["FID_float64_activations"].as_f64().unwrap(),
        FID_REL_TOL,
        "FID",
    );
    assert_eq!(m.top_k_counts.to_vec(), indices(&e["top_k_counts"]));
    assert_rel(
        m.diversity,
        e["diversity"].as_f64().unwrap(),
        REL_TOL,
        "Diversity",
    );
    assert_rel(
        m.multimodality.unwrap(),
        e["multimodality"].as_f64().unwrap(),
        REL_TOL,
        "MultiModality",
    );
    // Seeded draws stay within sampling error of the reference's draw.
    let seeded = evaluate_t2m(inputs, &T2mOptions::default()).unwrap();
    let want = e["diversity"].as_f64().unwrap();
    assert!(
        (seeded.diversity - want).abs() < 0.1 * want,
        "{}",
        seeded.diversity
    );
}

#[test]
fn distance_matrix_diagonal_is_the_batch_trace() {
    let c = case();
    let e = &c.expected;
    let bs = batch_size(e);
    let d = euclidean_distance_matrix(
        c.text.rows_slice(0, bs),
        c.motion.rows_slice(0, bs),
        c.text.dim(),
    );
    let trace: f64 = (0..bs).map(|i| f64::from(d[i * bs + i])).sum();
    assert_rel(
        trace,
        e["per_batch"][0]["trace"].as_f64().unwrap(),
        REL_TOL,
        "trace",
    );
}

#[test]
fn replication_statistics_match_reference() {
    let doc = load("replication_stats.json");
    let scalar = &doc["scalar"];
    let values: Vec<f64> = scalar["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let s = ReplicationStats::from_values(&values).unwrap();
    assert_rel(
        s.mean,
        scalar["mean"].as_f64().unwrap(),
        STATS_REL_TOL,
        "mean",
    );
    assert_rel(
        s.conf_interval,
        scalar["conf_interval"].as_f64().unwrap(),
        STATS_REL_TOL,
        "conf_interval",
    );
    let vector = &doc["vector_top123"];
    let rows: Vec<Vec<f64>> = vector["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    let stats = ReplicationStats::from_matrix(&rows).unwrap();
    assert_eq!(stats.len(), vector["mean"].as_array().unwrap().len());
    for (k, s) in stats.iter().enumerate() {
        assert_rel(
            s.mean,
            vector["mean"][k].as_f64().unwrap(),
            STATS_REL_TOL,
            "mean",
        );
        assert_rel(
            s.conf_interval,
            vector["conf_interval"][k].as_f64().unwrap(),
            STATS_REL_TOL,
            "conf_interval",
        );
    }
}
