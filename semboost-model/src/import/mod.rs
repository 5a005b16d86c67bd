//! Import of reference checkpoints (safetensors, or PyTorch `.pth/.pt` through burn-store's
//! reader) into our modules: SemanticBoost (`ema` container, `wq/wk/wv/wo` or packed
//! `in_proj_weight` split here) and MDM (packed attention, optional `model_avg`). The fixed
//! sinusoid tables are built by us (a stored copy is checked, never required). Unknown or
//! missing names → [`ModelError::KeyMismatch`](crate::ModelError::KeyMismatch) listing them; a
//! wrong shape → [`ModelError::ShapeMismatch`](crate::ModelError::ShapeMismatch) naming the
//! first such tensor and both shapes.

mod loader;
mod mdm;
mod semboost;
pub mod torchscript;
pub mod weights;

pub use loader::Loader;
pub use weights::{RawTensor, WeightMap};

use burn::tensor::Device;

use crate::camd::Camd;
use crate::error::Result;

/// Loads an MDM checkpoint into a model built from the matching config.
pub fn load_mdm(
    model: crate::mdm::Mdm,
    map: WeightMap,
    device: &Device,
) -> Result<crate::mdm::Mdm> {
    let mut loader = Loader::new(map, device);
    let model = mdm::load_mdm(&mut loader, model);
    loader.finish()?;
    Ok(model)
}

/// Loads a SemanticBoost (CAMD family) checkpoint; packed attention is split first.
pub fn load_camd(model: Camd, mut map: WeightMap, device: &Device) -> Result<Camd> {
    map.unpack_attention()?;
    let mut loader = Loader::new(map, device);
    let model = semboost::load_camd(&mut loader, model);
    loader.finish()?;
    Ok(model)
}
