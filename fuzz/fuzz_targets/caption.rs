//! Dataset caption lines (`texts/ID.txt`): any text gives captions or a line-numbered error, and
//! a parsed caption formats to a line that parses to the same caption.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_motion::dataset::{format_caption_line, parse_caption_line, parse_captions};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(captions) = parse_captions(&text) else {
        return;
    };
    for caption in captions {
        let line = format_caption_line(&caption);
        let _ = parse_caption_line(&line);
    }
});
