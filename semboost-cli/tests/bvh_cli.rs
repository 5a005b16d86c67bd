//! `semboost bvh import` on a file written by another program (issue #17): Blender's own
//! exporter, whose root OFFSET is the rest position and whose root channels are world positions.

use std::path::Path;
use std::process::Command;

use semboost_motion::io::motion_npy;

const BIN: &str = env!("CARGO_BIN_EXE_semboost");
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/bvh/blender_root_offset.bvh"
);
const SOURCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../testdata/bvh/blender_root_offset_source.npy"
);

#[test]
fn imports_blenders_export_where_the_joints_were() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("j.npy");
    let run = Command::new(BIN)
        .args(["bvh", "import", FIXTURE, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(FIXTURE).unwrap();
    let root_offset = text
        .lines()
        .find(|l| l.trim().starts_with("OFFSET"))
        .unwrap();
    assert_ne!(root_offset.trim(), "OFFSET 0.000000 0.000000 0.000000");
    let got = motion_npy::read_joints(&out).unwrap();
    let want = motion_npy::read_joints(Path::new(SOURCE)).unwrap();
    assert_eq!(got.len(), want.len());
    let worst = got
        .iter()
        .zip(&want)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (*x - *y).length()))
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "largest joint error {worst} m");
    assert!(tmp.path().join("j_rotations.npy").is_file());
}
