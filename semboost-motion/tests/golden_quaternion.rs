//! Quaternion / 6D helpers and the forward smoothing against
//! testdata/reference/humanml3d/quaternion_helpers.json (tolerance 1e-6, README).

mod common;

use common::{assert_close, flat, load};
use glam::{DQuat, DVec3, Quat, Vec3};
use semboost_motion::quaternion::{self as q, q64};
use semboost_motion::smoothing::gaussian_filter1d_nearest;

/// README tolerance for this file.
const TOL: f64 = 1e-6;

fn quats(v: &serde_json::Value) -> Vec<Quat> {
    flat(v)
        .chunks_exact(4)
        .map(|c| q::quat_from_wxyz([c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32]))
        .collect()
}

fn vecs(v: &serde_json::Value) -> Vec<Vec3> {
    flat(v)
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
        .collect()
}

fn wxyz(qs: &[Quat]) -> Vec<f64> {
    qs.iter()
        .flat_map(|&x| q::quat_to_wxyz(x).map(f64::from))
        .collect()
}

fn rows_of(m: glam::Mat3) -> Vec<f64> {
    (0..3)
        .flat_map(|i| m.row(i).to_array().map(f64::from))
        .collect()
}

#[test]
fn qinv_qmul_qrot() {
    let doc = load("quaternion_helpers.json");
    let got: Vec<Quat> = quats(&doc["qinv"]["q"]).into_iter().map(q::qinv).collect();
    assert_close("qinv", &wxyz(&got), &flat(&doc["qinv"]["expected"]), TOL);

    let (a, b) = (quats(&doc["qmul"]["q"]), quats(&doc["qmul"]["r"]));
    let got: Vec<Quat> = a.iter().zip(&b).map(|(&x, &y)| q::qmul(x, y)).collect();
    assert_close("qmul", &wxyz(&got), &flat(&doc["qmul"]["expected"]), TOL);

    let (qs, vs) = (quats(&doc["qrot"]["q"]), vecs(&doc["qrot"]["v"]));
    let got: Vec<f64> = qs
        .iter()
        .zip(&vs)
        .flat_map(|(&x, &v)| q::qrot(x, v).to_array().map(f64::from))
        .collect();
    assert_close("qrot", &got, &flat(&doc["qrot"]["expected"]), TOL);
}

#[test]
fn qbetween_including_parallel_pairs() {
    let doc = load("quaternion_helpers.json");
    let (a, b) = (vecs(&doc["qbetween"]["v0"]), vecs(&doc["qbetween"]["v1"]));
    let got: Vec<Quat> = a.iter().zip(&b).map(|(&x, &y)| q::qbetween(x, y)).collect();
    assert_close(
        "qbetween",
        &wxyz(&got),
        &flat(&doc["qbetween"]["expected"]),
        TOL,
    );
}

#[test]
fn matrices_and_cont6d() {
    let doc = load("quaternion_helpers.json");
    let qs = quats(&doc["quaternion_to_matrix"]["q"]);
    let got: Vec<f64> = qs
        .iter()
        .flat_map(|&x| rows_of(q::quat_to_matrix(x)))
        .collect();
    assert_close(
        "quaternion_to_matrix",
        &got,
        &flat(&doc["quaternion_to_matrix"]["expected"]),
        TOL,
    );

    let qs = quats(&doc["quaternion_to_cont6d"]["q"]);
    let got: Vec<f64> = qs
        .iter()
        .flat_map(|&x| q::quat_to_cont6d(x).map(f64::from))
        .collect();
    assert_close(
        "quaternion_to_cont6d",
        &got,
        &flat(&doc["quaternion_to_cont6d"]["expected"]),
        TOL,
    );

    let c6 = flat(&doc["cont6d_to_matrix"]["cont6d"]);
    let got: Vec<f64> = c6
        .chunks_exact(6)
        .flat_map(|c| rows_of(q::cont6d_to_matrix(std::array::from_fn(|k| c[k] as f32))))
        .collect();
    assert_close(
        "cont6d_to_matrix",
        &got,
        &flat(&doc["cont6d_to_matrix"]["expected"]),
        TOL,
    );
}

#[test]
fn qfix_in_float64() {
    let doc = load("quaternion_helpers.json");
    let (shape, values) = common::array(&doc["qfix"]["q_float64"]);
    let joints = shape[1];
    let seq: Vec<DQuat> = values
        .chunks_exact(4)
        .map(|c| q64::quat_from_wxyz([c[0], c[1], c[2], c[3]]))
        .collect();
    let got: Vec<f64> = q64::qfix_flat(&seq, joints)
        .iter()
        .flat_map(|&x| q64::quat_to_wxyz(x))
        .collect();
    assert_close("qfix", &got, &flat(&doc["qfix"]["expected"]), TOL);
}

#[test]
fn gaussian_filter1d_sigma20_nearest() {
    let doc = load("quaternion_helpers.json");
    let g = &doc["gaussian_filter1d_sigma20_nearest"];
    let keys: Vec<&String> = g
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| k.starts_with("x_"))
        .collect();
    assert!(!keys.is_empty());
    for key in keys {
        let x: Vec<DVec3> = flat(&g[key])
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        let expected_key = key.replacen("x_", "expected_", 1);
        let got: Vec<f64> = gaussian_filter1d_nearest(&x, 20.0)
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        assert_close(
            &format!("gaussian_filter1d {key}"),
            &got,
            &flat(&g[&expected_key]),
            TOL,
        );
    }
}
