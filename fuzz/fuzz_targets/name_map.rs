//! BVH name maps (`bvh import --name-map FILE`, issue #39): any text gives a map or an error
//! naming the line, and an accepted map imports a 22-joint BVH without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use semboost_motion::bvh::{import_bvh, parse_bvh, ImportOptions, NameMap};

/// A rig Blender wrote (testdata/bvh), so that any mapping has real joint names to map.
const RIG: &str = include_str!("../../testdata/bvh/blender_root_offset.bvh");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(names) = NameMap::parse(text) else {
        return;
    };
    let bvh = parse_bvh(RIG).expect("the committed rig parses");
    let options = ImportOptions {
        names,
        ..ImportOptions::default()
    };
    let _ = import_bvh(&bvh, &options);
});
