//! File-to-file conversions behind `semboost features` and `semboost joints`, so that library
//! users can do exactly what the CLI does. The outputs are checked before any input is read
//! (their extension, their folder, not an input: [`check_outputs`]) and written all or nothing
//! ([`OutputGroup`]) only after the whole computation succeeded.

use std::path::{Path, PathBuf};

use crate::features::{self, FeatureError, Features, Representation};
use crate::io::motion_npy;
use crate::io::npy::{self, NpyError};
use crate::io::{check_outputs, OutputError, OutputGroup, OutputSpec};
use crate::skeleton::JOINTS;

/// A conversion failure, naming the file involved.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    #[error(transparent)]
    Npy(#[from] NpyError),
    #[error("{}: {error}", path.display())]
    Feature { path: PathBuf, error: FeatureError },
    #[error("{}: {problem}", path.display())]
    Usage { path: PathBuf, problem: String },
    #[error(transparent)]
    Output(#[from] OutputError),
}

fn feature_err(path: &Path) -> impl FnOnce(FeatureError) -> ConvertError + '_ {
    move |error| ConvertError::Feature {
        path: path.to_path_buf(),
        error,
    }
}

/// Joints `.npy` (T, 22, 3) → features `.npy` (T − 1, 263), or (T − 1, 269) with the joint
/// rotations `.npy` (T, 22, 4). Returns the output shape.
pub fn joints_file_to_features(
    joints_path: &Path,
    rotations_path: Option<&Path>,
    repr: Representation,
    out: &Path,
) -> Result<[usize; 2], ConvertError> {
    let inputs: Vec<&Path> = [Some(joints_path), rotations_path]
        .into_iter()
        .flatten()
        .collect();
    check_outputs(&[OutputSpec::new(out, "--out", &["npy"])], &inputs)?;
    let joints = motion_npy::read_joints(joints_path)?;
    let features = match (repr, rotations_path) {
        (Representation::Hml263, _) => {
            features::features_263(&joints).map_err(feature_err(joints_path))?
        }
        (Representation::Rot269, Some(rot_path)) => {
            let rotations = motion_npy::read_rotations(rot_path)?;
            features::features_269(&joints, &rotations).map_err(feature_err(rot_path))?
        }
        (Representation::Rot269, None) => {
            return Err(ConvertError::Usage {
                path: joints_path.to_path_buf(),
                problem: "the 269 representation needs joint rotations (T, 22, 4)".into(),
            })
        }
    };
    motion_npy::write_features(out, &features)?;
    Ok([features.frames(), features.dim])
}

/// Features `.npy` (T, F) or (B, T, F), F = 263 or 269 → joints `.npy` (T, 22, 3) or
/// (B, T, 22, 3). With `rotations_out`, 269 inputs also write their joint rotations
/// ((…, T, 22, 4)). Returns the joints' shape.
pub fn features_file_to_joints(
    features_path: &Path,
    out: &Path,
    rotations_out: Option<&Path>,
) -> Result<Vec<usize>, ConvertError> {
    let mut outputs = vec![OutputSpec::new(out, "--out", &["npy"])];
    outputs.extend(rotations_out.map(|r| OutputSpec::new(r, "--rotations-out", &["npy"])));
    check_outputs(&outputs, &[features_path])?;
    let array = npy::read_array(features_path)?;
    let dim = *array.shape.last().unwrap_or(&0);
    let repr = Representation::from_width(dim).ok_or_else(|| ConvertError::Usage {
        path: features_path.to_path_buf(),
        problem: format!(
            "shape {:?}: the last axis must be 263 or 269 features",
            array.shape
        ),
    })?;
    let (batch, frames) = match array.shape.as_slice() {
        [t, _] => (None, *t),
        [b, t, _] => (Some(*b), *t),
        _ => {
            return Err(ConvertError::Usage {
                path: features_path.to_path_buf(),
                problem: format!("shape {:?}: expected (T, F) or (B, T, F)", array.shape),
            })
        }
    };
    if frames == 0 {
        return Err(feature_err(features_path)(FeatureError::TooFewFrames {
            frames: 0,
            min: 1,
        }));
    }
    motion_npy::expect_body(features_path, dim, &array.data)?;
    if rotations_out.is_some() && repr != Representation::Rot269 {
        return Err(ConvertError::Usage {
            path: features_path.to_path_buf(),
            problem: "only 269 features carry joint rotations".into(),
        });
    }
    let clips: Vec<Features> = array
        .data
        .chunks_exact(frames * dim)
        .map(|c| Features {
            dim,
            data: c.to_vec(),
        })
        .collect();
    let mut joints = Vec::with_capacity(array.data.len() / dim * JOINTS * 3);
    let mut rotations = Vec::new();
    for clip in &clips {
        let recovered = features::recover_joints(clip).map_err(feature_err(features_path))?;
        joints.extend(motion_npy::joints_to_flat(&recovered));
        if rotations_out.is_some() {
            let rots = features::recover_rotations_269(clip).map_err(feature_err(features_path))?;
            rotations.extend(motion_npy::rotations_to_flat(&rots));
        }
    }
    let lead: Vec<usize> = batch.into_iter().chain([frames]).collect();
    let joint_shape: Vec<usize> = lead.iter().copied().chain([JOINTS, 3]).collect();
    let mut group = OutputGroup::new();
    group.stage(out, |tmp| npy::write_f32(tmp, &joint_shape, &joints))?;
    if let Some(rot_path) = rotations_out {
        let rot_shape: Vec<usize> = lead.iter().copied().chain([JOINTS, 4]).collect();
        group.stage(rot_path, |tmp| npy::write_f32(tmp, &rot_shape, &rotations))?;
    }
    group.commit()?;
    Ok(joint_shape)
}
