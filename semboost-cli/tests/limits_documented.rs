//! The README's "Errors and limits" table states exactly the limits `semboost_motion::limits`
//! enforces (issue #18): every constant of that module is a row, with the same value.

use std::collections::BTreeMap;

use semboost_motion::limits;

const README: &str = include_str!("../../README.md");
const LIMITS_SOURCE: &str = include_str!("../../semboost-motion/src/limits.rs");

/// `name → value` of the README table rows "| `NAME` | VALUE | … |" in the section.
fn readme_limits() -> BTreeMap<String, f64> {
    let section = README
        .split("\n## Errors and limits\n")
        .nth(1)
        .expect("README has an \"Errors and limits\" section");
    let section = section.split("\n## ").next().unwrap();
    section
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let name = cells.get(1)?.strip_prefix('`')?.strip_suffix('`')?;
            let value: f64 = cells.get(2)?.replace('_', "").parse().ok()?;
            Some((name.to_string(), value))
        })
        .collect()
}

/// The names of the `pub const`s of `limits.rs`.
fn declared_limits() -> Vec<String> {
    LIMITS_SOURCE
        .lines()
        .filter_map(|l| l.strip_prefix("pub const "))
        .map(|l| l.split(':').next().unwrap().trim().to_string())
        .collect()
}

fn code_limits() -> BTreeMap<String, f64> {
    [
        ("MAX_MOTION_FRAMES", limits::MAX_MOTION_FRAMES as f64),
        ("MAX_GENERATED_FRAMES", limits::MAX_GENERATED_FRAMES as f64),
        ("MAX_SAMPLES", limits::MAX_SAMPLES as f64),
        ("MAX_MOTIONS", limits::MAX_MOTIONS as f64),
        ("MAX_STEPS", limits::MAX_STEPS as f64),
        ("MAX_GUIDANCE", limits::MAX_GUIDANCE as f64),
        ("MAX_SYNTH_CLIPS", limits::MAX_SYNTH_CLIPS as f64),
        ("MAX_BVH_DEPTH", limits::MAX_BVH_DEPTH as f64),
        ("MAX_BVH_JOINTS", limits::MAX_BVH_JOINTS as f64),
        ("MAX_BVH_JOINT_FRAMES", limits::MAX_BVH_JOINT_FRAMES as f64),
        ("MAX_CAPTION_CHARS", limits::MAX_CAPTION_CHARS as f64),
        ("MAX_CAPTIONS", limits::MAX_CAPTIONS as f64),
        ("MAX_MODEL_PARAMS", limits::MAX_MODEL_PARAMS as f64),
        ("MAX_FILE_BYTES", limits::MAX_FILE_BYTES as f64),
        ("MAX_TEXT_FILE_BYTES", limits::MAX_TEXT_FILE_BYTES as f64),
        ("MAX_EMBEDDING_DIM", limits::MAX_EMBEDDING_DIM as f64),
        ("MAX_THREADS", limits::MAX_THREADS as f64),
        ("MAX_RENDER_SIZE", limits::MAX_RENDER_SIZE as f64),
        ("MAX_RENDER_PANELS", limits::MAX_RENDER_PANELS as f64),
        ("MAX_RENDER_FRAMES", limits::MAX_RENDER_FRAMES as f64),
        ("MAX_ABS_COORD_M", limits::MAX_ABS_COORD_M as f64),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v))
    .collect()
}

#[test]
fn the_readme_table_states_every_limit_with_its_value() {
    let code = code_limits();
    let mut declared = declared_limits();
    declared.sort();
    assert_eq!(
        declared,
        code.keys().cloned().collect::<Vec<_>>(),
        "limits.rs declares limits this test does not list (add them here and to the README)"
    );
    assert_eq!(
        readme_limits(),
        code,
        "README \"Errors and limits\" vs semboost_motion::limits"
    );
}
