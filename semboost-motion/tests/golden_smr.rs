//! The 269 (`smr`) recovery against SemanticBoost's own `mdm/dataset/recover_smr.py`, run by
//! `benches/reference/make_released_fixtures.py` on random 269 features
//! (`testdata/released/smr/`): the position blocks recover the reference's joints, the 6D block
//! the reference's rotation matrices (`rotation_6d_to_matrix`, first two rows), and our heading
//! restoration is a pure turn about +Y of the reference's canonical joints.

use std::path::{Path, PathBuf};

use glam::{Mat3, Vec3};
use semboost_motion::features::Features;
use semboost_motion::features::{recover_from_269, recover_from_ric, recover_rotations_269};
use semboost_motion::io::npy;

/// Float32 arithmetic over a 24-frame cumulative sum of root velocities: the reference's own
/// f32 spread is ~1e-6; 1e-5 leaves room for our f64 accumulation.
const TOLERANCE: f32 = 1e-5;

fn smr(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../testdata/released/smr")
        .join(name)
}

fn features() -> Features {
    let array = npy::read_array(&smr("features.npy")).unwrap();
    assert_eq!(array.shape, vec![24, 269]);
    Features {
        dim: 269,
        data: array.data,
    }
}

fn reference(name: &str, shape: &[usize]) -> Vec<f32> {
    let array = npy::read_array(&smr(name)).unwrap();
    assert_eq!(array.shape, shape, "{name}");
    array.data
}

#[test]
fn position_blocks_recover_the_references_joints() {
    let want = reference("joints.npy", &[24, 22, 3]);
    let got = recover_from_ric(&features()).unwrap();
    let worst = got
        .iter()
        .flatten()
        .flat_map(|p| p.to_array())
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(worst <= TOLERANCE, "max abs err {worst}");
}

#[test]
fn rotation_block_recovers_the_references_matrices() {
    let want = reference("rotation_matrices.npy", &[24, 22, 3, 3]);
    let rotations = recover_rotations_269(&features()).unwrap();
    let mut worst = 0.0f32;
    for (t, frame) in rotations.iter().enumerate() {
        for (j, q) in frame.iter().enumerate() {
            // Row-major reference matrix vs ours (glam is column-major: transpose to compare).
            let m = Mat3::from_quat(*q).transpose().to_cols_array();
            let base = (t * 22 + j) * 9;
            for (a, b) in m.iter().zip(&want[base..base + 9]) {
                worst = worst.max((a - b).abs());
            }
        }
    }
    assert!(worst <= TOLERANCE, "max abs err {worst}");
}

#[test]
fn heading_restoration_is_a_turn_about_y_of_the_references_joints() {
    let want = reference("joints.npy", &[24, 22, 3]);
    let got = recover_from_269(&features()).unwrap();
    for (k, p) in got.iter().flatten().enumerate() {
        let r = Vec3::new(want[3 * k], want[3 * k + 1], want[3 * k + 2]);
        // Same height, same horizontal distance from the vertical axis through the origin.
        assert!(
            (p.y - r.y).abs() <= TOLERANCE,
            "joint {k}: y {} vs {}",
            p.y,
            r.y
        );
        let (hp, hr) = (
            Vec3::new(p.x, 0.0, p.z).length(),
            Vec3::new(r.x, 0.0, r.z).length(),
        );
        assert!((hp - hr).abs() <= 1e-4, "joint {k}: radius {hp} vs {hr}");
    }
    // One angle for all joints and frames.
    let angle = |a: Vec3, b: Vec3| (a.x * b.z - a.z * b.x).atan2(a.x * b.x + a.z * b.z);
    let r0 = Vec3::new(want[3], want[4], want[5]);
    let turn = angle(r0, got[0][1]);
    for (k, p) in got.iter().flatten().enumerate().skip(1) {
        let r = Vec3::new(want[3 * k], want[3 * k + 1], want[3 * k + 2]);
        if Vec3::new(r.x, 0.0, r.z).length() > 0.05 {
            let d = (angle(r, *p) - turn + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                - std::f32::consts::PI;
            assert!(
                d.abs() < 1e-3,
                "joint {k}: turned by {} not {turn}",
                angle(r, *p)
            );
        }
    }
}
