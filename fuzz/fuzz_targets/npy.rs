//! `.npy` reader: any bytes give an array or an `NpyError`, never a panic or a header-sized
//! allocation; the typed readers (joints, rotations, features) see the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_motion::io::npy;
use semboost_motion::io::motion_npy;

fuzz_target!(|data: &[u8]| {
    if let Ok(array) = npy::read_array_from_bytes(data, "fuzz.npy") {
        assert_eq!(array.data.len(), array.shape.iter().product::<usize>());
        let _ = motion_npy::joints_from_flat(&array.data);
        let _ = motion_npy::rotations_from_flat(&array.data);
    }
    // The file readers add the header-only path (npyz) and the shape checks.
    let path = common::scratch_file(data, "npy");
    let _ = npy::read_shape(&path);
    let _ = motion_npy::read_joints(&path);
    let _ = motion_npy::read_rotations(&path);
    let _ = motion_npy::read_features(&path);
});

mod common;
