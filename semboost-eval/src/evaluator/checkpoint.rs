//! Our own evaluator on disk: a directory with `evaluator.json` (the
//! [`EvaluatorTrainingConfig`] that rebuilds the networks) and `evaluator.bpk` (burn record).
//! Loading rebuilds from the config and checks every tensor's name and shape.

use super::{EvaluatorError, EvaluatorTrainingConfig, T2mEvaluator};
use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use semboost_motion::io::atomic_write_bytes;
use std::path::Path;

/// Configuration file of a saved evaluator.
pub const EVALUATOR_CONFIG_FILE: &str = "evaluator.json";
/// Weights file of a saved evaluator.
pub const EVALUATOR_WEIGHTS_FILE: &str = "evaluator.bpk";

fn io_err(path: &Path, source: std::io::Error) -> EvaluatorError {
    EvaluatorError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `evaluator` and `config` into `dir` (created if needed; each file atomically).
pub fn save_evaluator(
    dir: &Path,
    evaluator: &T2mEvaluator,
    config: &EvaluatorTrainingConfig,
) -> Result<(), EvaluatorError> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let weights = dir.join(EVALUATOR_WEIGHTS_FILE);
    let bytes = evaluator
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| EvaluatorError::malformed(weights.display().to_string(), e.to_string()))?;
    atomic_write_bytes(&weights, &bytes).map_err(|e| io_err(&weights, e))?;
    let config_path = dir.join(EVALUATOR_CONFIG_FILE);
    let json = serde_json::to_vec_pretty(config).expect("config serialises");
    atomic_write_bytes(&config_path, &json).map_err(|e| io_err(&config_path, e))
}

/// Loads an evaluator saved by [`save_evaluator`].
pub fn load_evaluator(
    dir: &Path,
    device: &Device,
) -> Result<(T2mEvaluator, EvaluatorTrainingConfig), EvaluatorError> {
    let config_path = dir.join(EVALUATOR_CONFIG_FILE);
    let weights = dir.join(EVALUATOR_WEIGHTS_FILE);
    for (path, what) in [
        (&config_path, "the evaluator configuration (evaluator.json)"),
        (&weights, "the evaluator weights (evaluator.bpk)"),
    ] {
        if !path.is_file() {
            return Err(EvaluatorError::Missing {
                path: path.clone(),
                what,
            });
        }
    }
    let text = std::fs::read(&config_path).map_err(|e| io_err(&config_path, e))?;
    let config: EvaluatorTrainingConfig = serde_json::from_slice(&text)
        .map_err(|e| EvaluatorError::malformed(config_path.display().to_string(), e.to_string()))?;
    let bytes = std::fs::read(&weights).map_err(|e| io_err(&weights, e))?;
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes))
        .map_err(|e| EvaluatorError::malformed(weights.display().to_string(), e.to_string()))?;
    let evaluator = config
        .init_evaluator(device)
        .try_load_record(record)
        .map_err(|e| {
            EvaluatorError::malformed(
                weights.display().to_string(),
                format!("weights do not match evaluator.json: {e}"),
            )
        })?;
    Ok((evaluator, config))
}
