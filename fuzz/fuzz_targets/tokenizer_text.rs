//! Text tokenizers on any caption text: our CLIP BPE tokenizer and the learned encoder's
//! word-level tokenizer (trained once on a few captions, then encoding the input; the input's
//! lines also train a fresh one).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use semboost_model::text::{CaptionTokenizer, CaptionTokenizerConfig, ClipTokenizer};

fn tokenizers() -> &'static (ClipTokenizer, CaptionTokenizer) {
    static TOKENIZERS: OnceLock<(ClipTokenizer, CaptionTokenizer)> = OnceLock::new();
    TOKENIZERS.get_or_init(|| {
        let clip = ClipTokenizer::new(77).expect("CLIP's context length is valid");
        let captions = [
            "a person walks forward.",
            "a man jumps up and down",
            "someone waves",
        ];
        let learned = CaptionTokenizer::train(&captions, &CaptionTokenizerConfig::new())
            .expect("training on fixed captions works");
        (clip, learned)
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (clip, learned) = tokenizers();
    let _ = clip.encode(text);
    let lines: Vec<&str> = text.lines().collect();
    let _ = clip.tokenize(&lines);
    if let Ok(ids) = learned.encode(text) {
        let _ = learned.decode(&ids);
    }
    let _ = learned.tokenize(&lines, 16);
    if lines.len() <= 8 {
        let config = CaptionTokenizerConfig::new().with_vocab_size(64);
        if let Ok(fresh) = CaptionTokenizer::train(&lines, &config) {
            let _ = fresh.tokenize(&lines, 8);
        }
    }
});
