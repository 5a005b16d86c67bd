//! `tokenizer.json` loaders: the Hugging Face loader (MiniLM) and the learned encoder's
//! `CaptionTokenizer::from_file`; a loaded tokenizer encodes a fixed caption batch.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_model::text::{load_tokenizer, tokenize_batch, CaptionTokenizer};

const CAPTIONS: [&str; 2] = ["a person walks forward and waves.", "Jump! twice, then sit"];

fuzz_target!(|data: &[u8]| {
    let path = common::scratch_file(data, "json");
    if let Ok(tokenizer) = load_tokenizer(&path) {
        let _ = tokenize_batch(&tokenizer, &CAPTIONS, 16, 0, 1);
    }
    if let Ok(tokenizer) = CaptionTokenizer::from_file(&path) {
        let _ = tokenizer.tokenize(&CAPTIONS, 16);
    }
});

mod common;
