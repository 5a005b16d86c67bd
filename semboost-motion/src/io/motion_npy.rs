//! Motion arrays as `.npy` files (docs/design.md §Motion conventions: float32, C order): joint
//! positions `(T, 22, 3)`, joint rotations `(T, 22, 4)` as `[w, x, y, z]`, features `(T, F)`.
//! Each reader checks the shape, the frame count against
//! [`MAX_MOTION_FRAMES`](crate::limits::MAX_MOTION_FRAMES) and, for joints, the coordinate range;
//! the file format itself is [`super::npy`]'s.

use std::path::Path;

use glam::{Quat, Vec3};

use super::npy::{read_array, unravel, write_f32, NpyArray, NpyError, NpyProblem};
use crate::features::{layout_263, Features, FEATURE_DIM_263, FEATURE_DIM_269};
use crate::limits::{MAX_ABS_COORD_M, MAX_MOTION_FRAMES};
use crate::skeleton::JOINTS;

fn expect_shape(path: &Path, array: &NpyArray, ok: bool, expected: &str) -> Result<(), NpyError> {
    if ok {
        Ok(())
    } else {
        Err(NpyError::new(
            path,
            NpyProblem::WrongShape {
                expected: expected.into(),
                found: array.shape.clone(),
            },
        ))
    }
}

/// A motion file has 1..=[`MAX_MOTION_FRAMES`] frames (its first axis).
fn expect_motion_frames(path: &Path, array: &NpyArray) -> Result<(), NpyError> {
    let frames = array.shape.first().copied().unwrap_or(0);
    if (1..=MAX_MOTION_FRAMES).contains(&frames) {
        return Ok(());
    }
    Err(NpyError::new(
        path,
        NpyProblem::WrongShape {
            expected: format!("1..={MAX_MOTION_FRAMES} frames on the first axis"),
            found: array.shape.clone(),
        },
    ))
}

/// Reads joint positions (T, 22, 3).
pub fn read_joints(path: &Path) -> Result<Vec<[Vec3; JOINTS]>, NpyError> {
    joints_from_array(path, &read_array(path)?)
}

/// Joint positions from an array already read from `path` (checked as [`read_joints`] checks:
/// shape, frame count, coordinate range), for callers that look at the shape first.
pub fn joints_from_array(path: &Path, array: &NpyArray) -> Result<Vec<[Vec3; JOINTS]>, NpyError> {
    let ok = array.shape.len() == 3 && array.shape[1] == JOINTS && array.shape[2] == 3;
    expect_shape(path, array, ok, "(T, 22, 3) joint positions")?;
    expect_motion_frames(path, array)?;
    if let Some(i) = array.data.iter().position(|v| v.abs() > MAX_ABS_COORD_M) {
        return Err(NpyError::new(
            path,
            NpyProblem::OutOfRange {
                index: unravel(i, &array.shape),
                value: array.data[i],
                expected: format!(
                    "a joint coordinate within ±{MAX_ABS_COORD_M} m (is the file in metres?)"
                ),
            },
        ));
    }
    Ok(joints_from_flat(&array.data))
}

/// Turns T·22·3 values into per-frame joint arrays (trailing partial frames are ignored).
pub fn joints_from_flat(data: &[f32]) -> Vec<[Vec3; JOINTS]> {
    data.chunks_exact(JOINTS * 3)
        .map(|frame| std::array::from_fn(|j| Vec3::from_slice(&frame[j * 3..j * 3 + 3])))
        .collect()
}

/// Flattens per-frame joints into T·22·3 values.
pub fn joints_to_flat(joints: &[[Vec3; JOINTS]]) -> Vec<f32> {
    joints
        .iter()
        .flat_map(|f| f.iter().flat_map(|p| p.to_array()))
        .collect()
}

/// Writes joint positions as (T, 22, 3) float32.
pub fn write_joints(path: &Path, joints: &[[Vec3; JOINTS]]) -> Result<(), NpyError> {
    write_f32(path, &[joints.len(), JOINTS, 3], &joints_to_flat(joints))
}

/// Reads joint rotations (T, 22, 4) stored `[w, x, y, z]`.
pub fn read_rotations(path: &Path) -> Result<Vec<[Quat; JOINTS]>, NpyError> {
    let array = read_array(path)?;
    let ok = array.shape.len() == 3 && array.shape[1] == JOINTS && array.shape[2] == 4;
    expect_shape(path, &array, ok, "(T, 22, 4) quaternions [w, x, y, z]")?;
    expect_motion_frames(path, &array)?;
    // A zero (or far from unit) quaternion is no rotation: normalising it gives NaN downstream.
    for (q, values) in array.data.chunks_exact(4).enumerate() {
        let norm = values.iter().map(|v| v * v).sum::<f32>().sqrt();
        if !(0.5..=2.0).contains(&norm) {
            return Err(NpyError::new(
                path,
                NpyProblem::OutOfRange {
                    index: vec![q / JOINTS, q % JOINTS],
                    value: norm,
                    expected: "quaternion norm near 1 (unit quaternions [w, x, y, z])".into(),
                },
            ));
        }
    }
    Ok(rotations_from_flat(&array.data))
}

/// Turns T·22·4 `[w, x, y, z]` values into per-frame quaternions.
pub fn rotations_from_flat(data: &[f32]) -> Vec<[Quat; JOINTS]> {
    data.chunks_exact(JOINTS * 4)
        .map(|frame| {
            std::array::from_fn(|j| {
                let q = &frame[j * 4..j * 4 + 4];
                Quat::from_xyzw(q[1], q[2], q[3], q[0])
            })
        })
        .collect()
}

/// Flattens per-frame quaternions into T·22·4 `[w, x, y, z]` values.
pub fn rotations_to_flat(rotations: &[[Quat; JOINTS]]) -> Vec<f32> {
    rotations
        .iter()
        .flat_map(|f| f.iter().flat_map(|q| [q.w, q.x, q.y, q.z]))
        .collect()
}

/// Writes joint rotations as (T, 22, 4) float32 `[w, x, y, z]`.
pub fn write_rotations(path: &Path, rotations: &[[Quat; JOINTS]]) -> Result<(), NpyError> {
    write_f32(
        path,
        &[rotations.len(), JOINTS, 4],
        &rotations_to_flat(rotations),
    )
}

/// Reads a feature matrix (T, F).
pub fn read_features(path: &Path) -> Result<Features, NpyError> {
    let array = read_array(path)?;
    let ok = array.shape.len() == 2 && array.shape[1] > 0;
    expect_shape(path, &array, ok, "(T, F) features")?;
    expect_motion_frames(path, &array)?;
    expect_body(path, array.shape[1], &array.data)?;
    Ok(Features {
        dim: array.shape[1],
        data: array.data,
    })
}

/// For 263- or 269-wide rows (`data`, any number of clips): no frame whose local joint
/// positions (`[4:67]`) are all zero, where every joint would sit on the pelvis — an all-zero
/// or placeholder file, which would otherwise decode to a motion of nothing.
pub fn expect_body(path: &Path, dim: usize, data: &[f32]) -> Result<(), NpyError> {
    if dim != FEATURE_DIM_263 && dim != FEATURE_DIM_269 {
        return Ok(());
    }
    let collapsed = data
        .chunks_exact(dim)
        .position(|row| row[layout_263::RIC].iter().all(|v| *v == 0.0));
    match collapsed {
        None => Ok(()),
        Some(frame) => Err(NpyError::new(
            path,
            NpyProblem::NotAMotion(format!(
                "row {frame}: its local joint positions (features 4..67) are all zero, so every \
                 joint would sit on the pelvis (an all-zero or placeholder file?)"
            )),
        )),
    }
}

/// Writes a feature matrix as (T, F) float32.
pub fn write_features(path: &Path, features: &Features) -> Result<(), NpyError> {
    write_f32(path, &[features.frames(), features.dim], &features.data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("j.npy");
        let joints: Vec<[Vec3; JOINTS]> = (0..3)
            .map(|t| std::array::from_fn(|j| Vec3::new(t as f32, j as f32, 0.5)))
            .collect();
        write_joints(&path, &joints).unwrap();
        assert_eq!(read_joints(&path).unwrap(), joints);
    }

    #[test]
    fn rotations_keep_wxyz_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.npy");
        let q = Quat::from_rotation_y(0.3);
        let rots = vec![[q; JOINTS]; 2];
        write_rotations(&path, &rots).unwrap();
        let raw = read_array(&path).unwrap();
        assert_eq!(raw.shape, vec![2, JOINTS, 4]);
        assert_eq!(raw.data[0], q.w);
        assert_eq!(raw.data[2], q.y);
        assert_eq!(read_rotations(&path).unwrap(), rots);
    }
}
