//! Helpers shared by the targets whose readers take a path: the input is written to one file per
//! fuzzing process (in `$TMPDIR`, a tmpfs on most machines) and read back from there.

#![allow(dead_code)]

use std::path::PathBuf;

/// Writes `data` to this process's scratch file with extension `ext` and returns its path.
pub fn scratch_file(data: &[u8], ext: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!(
        "semboost-fuzz-{}-{}.{ext}",
        std::process::id(),
        env!("CARGO_BIN_NAME")
    ));
    std::fs::write(&path, data).expect("the fuzzer's scratch file must be writable");
    path
}

/// Feeds `data`, saved with extension `ext`, to both checkpoint readers: the denoiser's
/// (`WeightMap`, with the q/k/v unpacking) and the text encoders' (`WeightFile`, every tensor
/// read at the shape it declares).
#[cfg(feature = "model")]
pub fn read_checkpoint(data: &[u8], ext: &str) {
    use semboost_model::import::WeightMap;
    use semboost_model::text::WeightFile;
    let path = scratch_file(data, ext);
    if let Ok(mut map) = WeightMap::open(&path) {
        let _ = map.unpack_attention();
    }
    if let Ok(file) = WeightFile::open(&path) {
        let names: Vec<String> = file.names().map(String::from).collect();
        for name in names {
            let shape = file.shape(&name).map(<[usize]>::to_vec).unwrap_or_default();
            let _ = file.read(&name, &shape);
        }
    }
}
