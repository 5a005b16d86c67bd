//! The dataset directory a run trains on: `[data] dir` (relative to the config file), or the
//! embedded procedural dataset (`semboost-synth`) generated — and enhanced by Semantic
//! Enhancement when `[data.synth] enhance`, in the frame of the features the run trains on
//! ([`describe_frame`]) — once into the run directory.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use semboost_enhance::dataset::DescribeFrame;
use semboost_motion::features::FEATURE_DIM_263;

use crate::data::config::{DataConfig, SynthSource};
use crate::error::{DiffusionError, Result};

/// The folder, under the run directory, that holds the generated dataset.
pub const GENERATED_DATA_DIR: &str = "data";

/// The dataset directory of `data` for a config in `base` and a run in `run_dir`, generated
/// first when it is the embedded one and not there yet.
pub fn prepare_dataset(data: &DataConfig, base: &Path, run_dir: &Path) -> Result<PathBuf> {
    if let Some(dir) = &data.dir {
        return Ok(base.join(dir));
    }
    let synth = data
        .synth
        .as_ref()
        .ok_or_else(|| DiffusionError::config("[data] needs `dir` or `synth`"))?;
    let root = run_dir.join(GENERATED_DATA_DIR);
    let raw = root.join("synth");
    let enhanced = root.join("enhanced");
    let wanted = if synth.enhance { &enhanced } else { &raw };
    if wanted.join("all.txt").is_file() {
        return Ok(wanted.clone());
    }
    std::fs::create_dir_all(&root).map_err(|e| DiffusionError::File {
        path: root.clone(),
        message: format!("cannot create it: {e}"),
    })?;
    if !raw.join("all.txt").is_file() {
        write_synth(synth, data.max_motion_length, &raw)?;
    }
    if synth.enhance {
        let options = semboost_enhance::dataset::DatasetOptions {
            frame: describe_frame(data.features),
            augment_rotations: synth.augment_rotations,
            ..Default::default()
        };
        semboost_enhance::dataset::enhance_dataset(&raw, &enhanced, &options, |_, _, _| {})
            .map_err(|e| DiffusionError::File {
                path: raw.clone(),
                message: format!("enhancing it: {e}"),
            })?;
    }
    Ok(wanted.clone())
}

/// Where the enhanced captions of a run's data are read from: the motion its features carry.
/// A 263 model sees every clip canonicalised (facing +Z at frame 0), so its compass words must
/// be those of the canonical motion; 269 features keep the world heading of the stored joints.
pub fn describe_frame(features: usize) -> DescribeFrame {
    if features == FEATURE_DIM_263 {
        DescribeFrame::Features263
    } else {
        DescribeFrame::Joints
    }
}

/// Generates the embedded dataset; the demo mix keeps every clip within the `window` frames the
/// batches are padded to.
fn write_synth(synth: &SynthSource, window: usize, out: &Path) -> Result<()> {
    let config = semboost_synth::SynthConfig {
        clips: synth.clips,
        seed: synth.seed,
        threads: 0,
    };
    let cancel = AtomicBool::new(false);
    let mix = synth.mix.for_window(window);
    semboost_synth::write_dataset_mix(out, &config, mix, &|_| {}, &cancel).map_err(|e| {
        DiffusionError::File {
            path: out.to_path_buf(),
            message: format!("generating the embedded dataset: {e}"),
        }
    })?;
    Ok(())
}
