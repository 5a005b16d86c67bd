//! PyTorch checkpoints: `torch.save` zips and legacy pickles (burn-store's reader) and TorchScript
//! archives (our pickle machine in `semboost-model/src/import/torchscript.rs`), through both the
//! denoiser reader (`WeightMap`) and the text-encoder reader (`WeightFile`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| common::read_checkpoint(data, "pt"));

mod common;
