//! Bad input never panics and never leaves an output file: wrong shapes, NaN/Inf, fewer than
//! two frames, truncated or corrupt .npy, unknown dtypes, Fortran order. Every error names the
//! file and the problem.

mod common;

use std::path::{Path, PathBuf};

use common::motion::{walk, Walk};
use semboost_motion::features::Features;
use semboost_motion::features::{self, FeatureError, Representation};
use semboost_motion::io::convert::{
    features_file_to_joints, joints_file_to_features, ConvertError,
};
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy::{self, NpyProblem};

/// A raw .npy file: `descr` like "<f4", shape, payload bytes.
fn npy_bytes(descr: &str, fortran: bool, shape: &[usize], payload: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let fortran = if fortran { "True" } else { "False" };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape_txt}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(payload);
    out
}

fn f32_payload(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn good_joints(frames: usize) -> Vec<f32> {
    let (joints, _) = walk(&Walk {
        frames,
        ..Walk::default()
    });
    motion_npy::joints_to_flat(&joints)
}

/// Converting `input` fails with a message naming it, and writes no output.
#[track_caller]
fn assert_conversion_fails(input: &Path, expect_in_message: &str) {
    let out = input.with_file_name("out.npy");
    let err = joints_file_to_features(input, None, Representation::Hml263, &out).unwrap_err();
    let msg = err.to_string();
    let name = input.file_name().unwrap().to_str().unwrap();
    assert!(msg.contains(name), "message {msg:?} does not name {name}");
    assert!(
        msg.contains(expect_in_message),
        "message {msg:?} lacks {expect_in_message:?}"
    );
    assert!(!out.exists(), "partial output written for {name}");
    let leftovers: Vec<_> = std::fs::read_dir(input.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn corrupt_and_unsupported_files_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = good_joints(5);
    let good = npy_bytes("<f4", false, &[5, 22, 3], &f32_payload(&data));

    assert_conversion_fails(
        &write(d, "truncated.npy", &good[..good.len() - 7]),
        "truncated",
    );
    assert_conversion_fails(
        &write(d, "garbage.npy", b"this is not an npy file at all"),
        "corrupt",
    );
    assert_conversion_fails(&write(d, "empty.npy", b""), "corrupt");
    let mut trailing = good.clone();
    trailing.extend([0u8; 3]);
    assert_conversion_fails(&write(d, "trailing.npy", &trailing), "unexpected bytes");
    let ints: Vec<u8> = data
        .iter()
        .flat_map(|&v| (v as i32).to_le_bytes())
        .collect();
    assert_conversion_fails(
        &write(d, "ints.npy", &npy_bytes("<i4", false, &[5, 22, 3], &ints)),
        "unsupported dtype",
    );
    let halves = vec![0u8; 5 * 22 * 3 * 2];
    assert_conversion_fails(
        &write(
            d,
            "half.npy",
            &npy_bytes("<f2", false, &[5, 22, 3], &halves),
        ),
        "unsupported dtype",
    );
    assert_conversion_fails(
        &write(
            d,
            "fortran.npy",
            &npy_bytes("<f4", true, &[5, 22, 3], &f32_payload(&data)),
        ),
        "Fortran",
    );
    assert_conversion_fails(&d.join("does_not_exist.npy"), "cannot read");
}

#[test]
fn wrong_shapes_and_values_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = good_joints(5);
    let wrong = npy_bytes("<f4", false, &[5, 21, 3], &f32_payload(&data[..5 * 21 * 3]));
    assert_conversion_fails(&write(d, "joints21.npy", &wrong), "wrong shape");
    let flat = npy_bytes("<f4", false, &[5 * 66], &f32_payload(&data));
    assert_conversion_fails(&write(d, "flat.npy", &flat), "wrong shape");

    for (name, bad) in [
        ("nan.npy", f32::NAN),
        ("inf.npy", f32::INFINITY),
        ("neginf.npy", f32::NEG_INFINITY),
    ] {
        let mut values = data.clone();
        values[3 * 66 + 7] = bad;
        let path = write(
            d,
            name,
            &npy_bytes("<f4", false, &[5, 22, 3], &f32_payload(&values)),
        );
        assert_conversion_fails(&path, "non-finite");
        let err = motion_npy::read_joints(&path).unwrap_err();
        assert!(
            matches!(err.problem, NpyProblem::NonFinite { ref index, .. } if index == &vec![3, 2, 1])
        );
    }
    // float64 values beyond f32's range become ±inf when narrowed: also rejected.
    let mut wide: Vec<u8> = data
        .iter()
        .flat_map(|&v| (v as f64).to_le_bytes())
        .collect();
    wide[..8].copy_from_slice(&1e300f64.to_le_bytes());
    assert_conversion_fails(
        &write(
            d,
            "huge64.npy",
            &npy_bytes("<f8", false, &[5, 22, 3], &wide),
        ),
        "non-finite",
    );
}

#[test]
fn fewer_than_two_frames_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let one = good_joints(2)[..66].to_vec();
    assert_conversion_fails(
        &write(
            d,
            "one.npy",
            &npy_bytes("<f4", false, &[1, 22, 3], &f32_payload(&one)),
        ),
        "1 frame",
    );
    assert_conversion_fails(
        &write(d, "zero.npy", &npy_bytes("<f4", false, &[0, 22, 3], &[])),
        "0 frame",
    );
    assert!(matches!(
        features::features_263(&[]),
        Err(FeatureError::TooFewFrames { .. })
    ));
}

#[test]
fn big_endian_and_float64_inputs_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = good_joints(6);
    let be: Vec<u8> = data.iter().flat_map(|v| v.to_be_bytes()).collect();
    let be_path = write(d, "be.npy", &npy_bytes(">f4", false, &[6, 22, 3], &be));
    let f64s: Vec<u8> = data
        .iter()
        .flat_map(|&v| (v as f64).to_le_bytes())
        .collect();
    let f64_path = write(d, "f64.npy", &npy_bytes("<f8", false, &[6, 22, 3], &f64s));
    assert_eq!(npy::read_array(&be_path).unwrap().data, data);
    assert_eq!(npy::read_array(&f64_path).unwrap().data, data);
    let out = d.join("f.npy");
    assert_eq!(
        joints_file_to_features(&f64_path, None, Representation::Hml263, &out).unwrap(),
        [5, 263]
    );
}

#[test]
fn rotations_must_match_the_joints() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (joints, rots) = walk(&Walk {
        frames: 8,
        ..Walk::default()
    });
    let jp = d.join("j.npy");
    motion_npy::write_joints(&jp, &joints).unwrap();
    let rp = d.join("r.npy");
    motion_npy::write_rotations(&rp, &rots[..7]).unwrap();
    let out = d.join("out.npy");
    let err = joints_file_to_features(&jp, Some(&rp), Representation::Rot269, &out).unwrap_err();
    assert!(
        matches!(
            err,
            ConvertError::Feature {
                error: FeatureError::FrameCountMismatch { .. },
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("r.npy"));
    assert!(!out.exists());
    // 269 without rotations is a usage error.
    assert!(matches!(
        joints_file_to_features(&jp, None, Representation::Rot269, &out),
        Err(ConvertError::Usage { .. })
    ));
    // Rotations of the wrong shape.
    let bad = d.join("bad_rot.npy");
    npy::write_f32(&bad, &[8, 22, 3], &vec![0.0; 8 * 66]).unwrap();
    let err = joints_file_to_features(&jp, Some(&bad), Representation::Rot269, &out).unwrap_err();
    assert!(err.to_string().contains("bad_rot.npy") && err.to_string().contains("wrong shape"));
    // Zero quaternions are not rotations.
    npy::write_f32(&bad, &[8, 22, 4], &vec![0.0; 8 * 88]).unwrap();
    let err = joints_file_to_features(&jp, Some(&bad), Representation::Rot269, &out).unwrap_err();
    assert!(
        err.to_string().contains("bad_rot.npy") && err.to_string().contains("quaternion norm"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_features_are_rejected_by_recovery() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("joints.npy");
    for (name, shape) in [
        ("w100.npy", vec![4, 100]),
        ("w263_4d.npy", vec![1, 1, 4, 263]),
        ("empty.npy", vec![0, 263]),
    ] {
        let n: usize = shape.iter().product();
        let path = d.join(name);
        npy::write_f32(&path, &shape, &vec![0.0; n]).unwrap();
        let err = features_file_to_joints(&path, &out, None).unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
        assert!(!out.exists());
    }
    let mut f = Features::zeros(3, 263);
    f.data[5] = f32::NAN;
    assert!(matches!(
        features::recover_from_ric(&f),
        Err(FeatureError::NonFinite { frame: 0 })
    ));
    let f = Features::zeros(3, 269);
    // All-zero 6D rotations are degenerate: an error, not NaN joints.
    assert!(matches!(
        features::recover_from_269(&f),
        Err(FeatureError::Degenerate { .. })
    ));
    assert!(matches!(
        features::recover_rotations_269(&f),
        Err(FeatureError::Degenerate { .. })
    ));
    // 263 features have no rotations to write.
    let path = d.join("f263.npy");
    npy::write_f32(&path, &[3, 263], &vec![0.1; 3 * 263]).unwrap();
    assert!(matches!(
        features_file_to_joints(&path, &out, Some(&d.join("r.npy"))),
        Err(ConvertError::Usage { .. })
    ));
    // All-zero features are not a motion: every joint would sit on the pelvis.
    let zeros = d.join("zeros.npy");
    npy::write_f32(&zeros, &[3, 263], &vec![0.0; 3 * 263]).unwrap();
    let err = features_file_to_joints(&zeros, &out, None).unwrap_err();
    assert!(err.to_string().contains("row 0"), "{err}");
    assert!(!out.exists());
}

#[test]
fn writers_refuse_non_finite_and_mismatched_data() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.npy");
    semboost_motion::assert_err!(
        npy::write_f32(&path, &[2, 2], &[1.0, 2.0, 3.0]),
        Err(semboost_motion::io::npy::NpyError {
            problem: semboost_motion::io::npy::NpyProblem::LengthMismatch { .. },
            ..
        })
    );
    semboost_motion::assert_err!(
        npy::write_f32(&path, &[2], &[1.0, f32::INFINITY]),
        Err(semboost_motion::io::npy::NpyError {
            problem: semboost_motion::io::npy::NpyProblem::NonFinite { .. },
            ..
        })
    );
    assert!(!path.exists());
}
