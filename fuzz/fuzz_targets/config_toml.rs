//! TOML configs: the model config (`DenoiserSpec`, `configs/models/*.toml`) and the train config
//! (`ExperimentConfig`, `configs/*.toml` and each checkpoint's `config.toml`). Any text gives a
//! config or an error; an accepted config resolves (size checks) without building a model.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use semboost_diffusion::checkpoint::ExperimentConfig;
use semboost_model::DenoiserSpec;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = DenoiserSpec::from_toml_str(text) {
        let _ = spec.resolve();
    }
    if let Ok(config) = ExperimentConfig::from_toml_str(text, Path::new("fuzz.toml")) {
        let _ = config.resolved_model().resolve();
        let _ = config.to_toml();
    }
});
