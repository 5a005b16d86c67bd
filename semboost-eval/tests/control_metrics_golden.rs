//! OmniControl's foot skating ratio (`calculate_skating_ratio`), run by
//! testdata/control/make_skating_golden.py on four synthetic motions, against
//! `semboost_eval::metrics::skating_ratio`.

use std::path::Path;

use semboost_eval::metrics::skating_ratio;
use semboost_motion::io::{motion_npy, npy};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../testdata/control");

#[test]
fn skating_ratio_matches_omnicontrol() {
    let array = npy::read_array(&Path::new(DIR).join("skating_motions.npy")).unwrap();
    let [motions, frames, 22, 3] = array.shape[..] else {
        panic!("shape {:?}", array.shape)
    };
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(DIR).join("skating_golden.json")).unwrap(),
    )
    .unwrap();
    let expected: Vec<f64> = golden["ratios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(expected.len(), motions);
    let per_motion = frames * 22 * 3;
    for (b, want) in expected.iter().enumerate() {
        let joints = motion_npy::joints_from_flat(&array.data[b * per_motion..][..per_motion]);
        let got = skating_ratio(&joints, 20.0);
        assert!((got - want).abs() < 1e-12, "motion {b}: {got} vs {want}");
    }
    // The cases differ: walking, sliding and mixed feet are not all one number.
    assert!(expected.iter().any(|&r| r < 0.6) && expected.iter().any(|&r| r > 0.85));
}
