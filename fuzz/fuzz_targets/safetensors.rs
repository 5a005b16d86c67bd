//! safetensors checkpoints: the denoiser reader (`WeightMap`, with the q/k/v unpacking) and the
//! text-encoder reader (`WeightFile`, every tensor read at its own shape).
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_model::import::WeightMap;
use semboost_model::text::WeightFile;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch_file(data, "safetensors");
    if let Ok(mut map) = WeightMap::open(&path) {
        let _ = map.unpack_attention();
    }
    if let Ok(file) = WeightFile::open(&path) {
        read_all(&file);
    }
});

/// Reads every tensor of `file` at the shape it declares.
fn read_all(file: &WeightFile) {
    let names: Vec<String> = file.names().map(String::from).collect();
    for name in names {
        let shape = file.shape(&name).map(<[usize]>::to_vec).unwrap_or_default();
        let _ = file.read(&name, &shape);
    }
}

mod common;
