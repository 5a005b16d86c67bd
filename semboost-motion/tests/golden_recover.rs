//! Features → joints against testdata/reference/humanml3d/joints_from_features.json: every
//! case, unbatched and batched (tolerance 1e-5, README).

mod common;

use common::{array, assert_close, cases, flat, load};
use glam::Vec3;
use semboost_motion::features::Features;
use semboost_motion::features::{
    recover_from_ric, recover_from_ric_batch, recover_from_rot, recover_root_rot_pos,
};
use semboost_motion::skeleton::{JOINTS, TARGET_OFFSETS};

/// README: 1e-5 (largest observed 3.9e-7).
const TOL: f64 = 1e-5;

fn flat_joints(clips: &[[Vec3; JOINTS]]) -> Vec<f64> {
    clips
        .iter()
        .flat_map(|f| f.iter().flat_map(|p| p.to_array().map(f64::from)))
        .collect()
}

#[test]
fn recovery_matches_reference() {
    let doc = load("joints_from_features.json");
    assert!(!cases(&doc).is_empty());
    let mut saw_batched = false;
    for case in cases(&doc) {
        let name = case["name"].as_str().unwrap();
        let (shape, input) = array(&case["input_features"]);
        let data: Vec<f32> = input.iter().map(|&v| v as f32).collect();
        let exp = &case["expected"];
        let dim = *shape.last().unwrap();
        let clips: Vec<Features> = data
            .chunks_exact(shape[shape.len() - 2] * dim)
            .map(|c| Features {
                dim,
                data: c.to_vec(),
            })
            .collect();

        // Root rotation and position, clip by clip (batched cases are B clips back to back).
        let mut rots = Vec::new();
        let mut pos = Vec::new();
        for clip in &clips {
            let (r, p) = recover_root_rot_pos(clip).unwrap();
            rots.extend(r.iter().flat_map(|q| [q.w, q.x, q.y, q.z].map(f64::from)));
            pos.extend(p.iter().flat_map(|v| v.to_array().map(f64::from)));
        }
        assert_close(
            &format!("{name} r_rot_quat"),
            &rots,
            &flat(&exp["r_rot_quat"]),
            TOL,
        );
        assert_close(&format!("{name} r_pos"), &pos, &flat(&exp["r_pos"]), TOL);

        let joints = if shape.len() == 3 {
            saw_batched = true;
            let batch = recover_from_ric_batch(&shape, &data).unwrap();
            assert_eq!(batch.len(), shape[0]);
            batch.concat()
        } else {
            recover_from_ric(&clips[0]).unwrap()
        };
        assert_close(
            &format!("{name} recover_from_ric"),
            &flat_joints(&joints),
            &flat(&exp["recover_from_ric"]),
            TOL,
        );

        if let Some(expected) = exp.get("recover_from_rot_tgt_offsets") {
            assert_eq!(shape.len(), 2, "recover_from_rot cases are unbatched");
            let got = recover_from_rot(&clips[0], &TARGET_OFFSETS).unwrap();
            assert_close(
                &format!("{name} recover_from_rot"),
                &flat_joints(&got),
                &flat(expected),
                TOL,
            );
        }
    }
    assert!(saw_batched, "the reference file has a batched case");
}
