//! `process_file` against testdata/reference/humanml3d/features_from_joints.json (every case;
//! tolerances from the reference README).

mod common;

use common::{array, assert_close, cases, flat, load};
use glam::DVec3;
use semboost_motion::features::layout_263::FOOT_CONTACT;
use semboost_motion::features::{features_263, process_file, to_f64, Pose64};
use semboost_motion::skeleton::JOINTS;

/// README: positions 1e-5.
const POSITION_TOL: f64 = 1e-5;
/// README: features 1e-4 (largest observed 2.2e-5 in the 6D block).
const FEATURE_TOL: f64 = 1e-4;
/// Quaternions are float32 outputs of the same IK as the positions.
const QUAT_TOL: f64 = 1e-5;

fn poses(values: &[f64]) -> Vec<Pose64> {
    values
        .chunks_exact(JOINTS * 3)
        .map(|f| std::array::from_fn(|j| DVec3::new(f[3 * j], f[3 * j + 1], f[3 * j + 2])))
        .collect()
}

fn flat_poses(p: &[Pose64]) -> Vec<f64> {
    p.iter()
        .flat_map(|f| f.iter().flat_map(|v| v.to_array()))
        .collect()
}

#[test]
fn process_file_matches_reference() {
    let doc = load("features_from_joints.json");
    assert!(!cases(&doc).is_empty());
    for case in cases(&doc) {
        let name = case["name"].as_str().unwrap();
        let (shape, input) = array(&case["input_joints_float64"]);
        assert_eq!(&shape[1..], &[JOINTS, 3], "{name}");
        let thre = case["feet_thre"].as_f64().unwrap();
        let out = process_file(&poses(&input), thre).unwrap();
        let exp = &case["expected"];

        assert_close(
            &format!("{name} uniform_skeleton_positions"),
            &flat_poses(&out.uniform_positions),
            &flat(&exp["uniform_skeleton_positions"]),
            POSITION_TOL,
        );
        let floor = exp["floor_height"].as_f64().unwrap();
        assert!(
            (out.floor_height - floor).abs() <= POSITION_TOL,
            "{name} floor {} vs {floor}",
            out.floor_height
        );
        assert_close(
            &format!("{name} global_positions"),
            &flat_poses(&out.global_positions),
            &flat(&exp["global_positions"]),
            POSITION_TOL,
        );
        let quats: Vec<f64> = out
            .ik_quats
            .iter()
            .flat_map(|f| f.iter().flat_map(|q| [q.w, q.x, q.y, q.z]))
            .collect();
        assert_close(
            &format!("{name} ik quats"),
            &quats,
            &flat(&exp["ik_quat_params_smooth_forward"]),
            QUAT_TOL,
        );

        let (fshape, expected) = array(&exp["features"]);
        assert_eq!(fshape, vec![shape[0] - 1, 263], "{name}");
        assert_eq!(out.features.frames(), shape[0] - 1);
        let got: Vec<f64> = out.features.data.iter().map(|&v| v as f64).collect();
        assert_close(&format!("{name} features"), &got, &expected, FEATURE_TOL);
        // Foot contacts are exact.
        for t in 0..fshape[0] {
            for k in FOOT_CONTACT {
                assert_eq!(
                    got[t * 263 + k],
                    expected[t * 263 + k],
                    "{name} contact row {t} dim {k}"
                );
            }
        }
    }
}

/// The f32 fast path (`features_263`, used by the CLI) gives process_file's numbers, and the
/// reference's within tolerance from float32 input.
#[test]
fn fast_path_matches_process_file() {
    let doc = load("features_from_joints.json");
    for case in cases(&doc) {
        let name = case["name"].as_str().unwrap();
        let input = flat(&case["input_joints_float64"]);
        let joints: Vec<[glam::Vec3; JOINTS]> = input
            .chunks_exact(JOINTS * 3)
            .map(|f| {
                std::array::from_fn(|j| {
                    glam::Vec3::new(f[3 * j] as f32, f[3 * j + 1] as f32, f[3 * j + 2] as f32)
                })
            })
            .collect();
        let fast = features_263(&joints).unwrap();
        let full = process_file(
            &to_f64(&joints),
            semboost_motion::skeleton::FEET_THRESHOLD as f64,
        )
        .unwrap();
        assert_eq!(fast, full.features, "{name}");
        let got: Vec<f64> = fast.data.iter().map(|&v| v as f64).collect();
        assert_close(
            &format!("{name} f32 input"),
            &got,
            &flat(&case["expected"]["features"]),
            FEATURE_TOL,
        );
    }
}
