//! The shipped demo model (`models/demo`), loaded once per test binary, and the DDIM settings
//! the tests on it sample with.

use std::path::Path;
use std::sync::OnceLock;

use semboost_diffusion::LoadedModel;
use semboost_diffusion::{Respacing, SamplerConfig, SamplerKind};

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");

/// The demo model on the test device.
pub fn model() -> &'static LoadedModel {
    static MODEL: OnceLock<LoadedModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        LoadedModel::load(Path::new(DEMO), &semboost_model::test_device()).expect("demo model")
    })
}

/// Guided DDIM (2.5) with `steps` respaced steps and `seed`.
pub fn ddim(steps: usize, seed: u64) -> SamplerConfig {
    SamplerConfig {
        kind: SamplerKind::Ddim,
        respacing: Respacing::Steps(steps),
        guidance_scale: Some(2.5),
        seed,
        ..SamplerConfig::default()
    }
}
