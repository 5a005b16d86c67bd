//! safetensors checkpoints: the denoiser reader (`WeightMap`, with the q/k/v unpacking) and the
//! text-encoder reader (`WeightFile`, every tensor read at its own shape).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| common::read_checkpoint(data, "safetensors"));

mod common;
