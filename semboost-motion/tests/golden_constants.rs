//! Skeleton and layout constants against testdata/reference/humanml3d/constants.json (exact).

mod common;

use common::load;
use semboost_motion::features::{layout_263, FEATURE_DIM_263};
use semboost_motion::skeleton::*;

fn usize_list(v: &serde_json::Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn f32_rows(v: &serde_json::Value) -> Vec<[f32; 3]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let r = r.as_array().unwrap();
            std::array::from_fn(|k| r[k].as_f64().unwrap() as f32)
        })
        .collect()
}

#[test]
fn skeleton_constants_match() {
    let c = load("constants.json");
    assert_eq!(c["joints_num"].as_u64().unwrap() as usize, JOINTS);
    assert_eq!(c["fps"].as_f64().unwrap() as f32, FPS);
    assert_eq!(c["feature_dim"].as_u64().unwrap() as usize, FEATURE_DIM_263);
    let names: Vec<&str> = c["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names, JOINT_NAMES);
    assert_eq!(f32_rows(&c["t2m_raw_offsets"]), RAW_OFFSETS);
    let chains: Vec<Vec<usize>> = c["t2m_kinematic_chain"]
        .as_array()
        .unwrap()
        .iter()
        .map(usize_list)
        .collect();
    assert_eq!(
        chains,
        KINEMATIC_CHAIN
            .iter()
            .map(|c| c.to_vec())
            .collect::<Vec<_>>()
    );
    let parents: Vec<i32> = c["parents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_i64().unwrap() as i32)
        .collect();
    assert_eq!(parents, PARENTS);
    assert_eq!(usize_list(&c["face_joint_indx"]), FACE_JOINTS);
    assert_eq!(usize_list(&c["fid_l"]), LEFT_FOOT_JOINTS);
    assert_eq!(usize_list(&c["fid_r"]), RIGHT_FOOT_JOINTS);
    assert_eq!(c["l_idx1"].as_u64().unwrap() as usize, LEG_LENGTH_JOINTS.0);
    assert_eq!(c["l_idx2"].as_u64().unwrap() as usize, LEG_LENGTH_JOINTS.1);
    assert_eq!(c["feet_thre"].as_f64().unwrap() as f32, FEET_THRESHOLD);
    assert_eq!(f32_rows(&c["tgt_offsets_float32"]), TARGET_OFFSETS);
    let lengths: Vec<f32> = c["tgt_bone_lengths_float32"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    for (j, &len) in lengths.iter().enumerate() {
        assert!(
            (target_bone_length(j) - len).abs() <= f32::EPSILON * len,
            "bone {j}"
        );
    }
}

#[test]
fn feature_layout_matches() {
    let c = load("constants.json");
    let blocks = c["feature_layout"].as_array().unwrap();
    assert_eq!(blocks.len(), layout_263::BLOCKS.len());
    for (block, range) in blocks.iter().zip(layout_263::BLOCKS) {
        let start = block["start"].as_u64().unwrap() as usize;
        let end = block["end"].as_u64().unwrap() as usize;
        assert_eq!(start..end, range, "{}", block["name"]);
    }
}
