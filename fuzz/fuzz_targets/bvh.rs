//! BVH parser and importer: any text gives a `Bvh` or a `BvhError`; a parsed file is imported
//! (22-joint mapping, resampling, fitting) and written back, and the written text parses again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_motion::bvh::{import_bvh, parse_bvh, write_bvh, ImportOptions};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(bvh) = parse_bvh(&text) else {
        return;
    };
    let _ = import_bvh(&bvh, &ImportOptions::default());
    let mut out = Vec::new();
    write_bvh(&mut out, &bvh).expect("writing to memory cannot fail");
    let again = parse_bvh(&String::from_utf8(out).expect("the writer writes UTF-8"));
    assert!(again.is_ok(), "a written BVH must parse again: {again:?}");
});
