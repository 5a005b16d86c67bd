//! Shared helpers for the golden tests: reading the reference JSON files.
#![allow(dead_code)]

pub mod motion;

use serde_json::Value;

pub const REFERENCE_DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/reference/humanml3d"
);

pub fn load(name: &str) -> Value {
    let path = format!("{REFERENCE_DIR}/{name}");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Flattens a nested JSON number array; returns (shape, values).
pub fn array(v: &Value) -> (Vec<usize>, Vec<f64>) {
    let mut shape = Vec::new();
    let mut cur = v;
    while let Value::Array(a) = cur {
        shape.push(a.len());
        match a.first() {
            Some(first) => cur = first,
            None => break,
        }
    }
    let mut out = Vec::new();
    flatten(v, &mut out);
    (shape, out)
}

fn flatten(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Array(a) => a.iter().for_each(|x| flatten(x, out)),
        Value::Number(n) => out.push(n.as_f64().expect("number")),
        other => panic!("not a number: {other}"),
    }
}

pub fn flat(v: &Value) -> Vec<f64> {
    array(v).1
}

/// Largest absolute difference, with its index.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> (f64, usize) {
    assert_eq!(a.len(), b.len(), "length mismatch");
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| ((x - y).abs(), i))
        .fold((0.0, 0), |acc, d| if d.0 > acc.0 { d } else { acc })
}

#[track_caller]
pub fn assert_close(what: &str, got: &[f64], expected: &[f64], tol: f64) {
    let (d, i) = max_abs_diff(got, expected);
    eprintln!("{what}: max abs diff {d:e}");
    assert!(
        d <= tol,
        "{what}: max |diff| {d:e} at flat index {i} (got {}, expected {}), tolerance {tol:e}",
        got[i],
        expected[i]
    );
}

/// Every case of a reference file's `cases` array.
pub fn cases(v: &Value) -> &Vec<Value> {
    v["cases"].as_array().expect("cases array")
}
