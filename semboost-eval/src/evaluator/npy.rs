//! `.npy` reading for the evaluator's files (GloVe vectors, mean/std) through
//! `semboost_motion::io::npy`, with absent files reported as [`EvaluatorError::Missing`].

use super::EvaluatorError;
use semboost_motion::io::npy::read_array;
use std::path::Path;

/// Reads a float32/float64 C-order `.npy` file: `(shape, values)`.
pub fn read_f32(path: &Path) -> Result<(Vec<usize>, Vec<f32>), EvaluatorError> {
    if !path.exists() {
        return Err(EvaluatorError::Missing {
            path: path.to_path_buf(),
            what: "a .npy array",
        });
    }
    let array = read_array(path).map_err(|e| {
        EvaluatorError::malformed(path.display().to_string(), e.problem.to_string())
    })?;
    Ok((array.shape, array.data))
}
