//! Bounded reads of whole files (issue #39): a config, prompts or caption file is read up to
//! [`MAX_TEXT_FILE_BYTES`], so `--config /dev/zero` or a mistaken multi-gigabyte file is an
//! error naming the limit after at most that many bytes, not a read of the whole device.

use std::io::Read;
use std::path::Path;

use crate::limits::MAX_TEXT_FILE_BYTES;

/// The bytes of `path`, at most `max` of them: a longer file (or an endless device) is an
/// error saying so. The message does not name the path: callers add it, as for any I/O error.
pub fn read_bounded(path: &Path, max: u64, limit_name: &str) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(std::io::Error::other(format!(
            "larger than {max} bytes, the most read from such a file (limits::{limit_name})"
        )));
    }
    Ok(bytes)
}

/// A UTF-8 text file of at most [`MAX_TEXT_FILE_BYTES`] (configs, prompts, captions, name maps).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    let bytes = read_bounded(path, MAX_TEXT_FILE_BYTES, "MAX_TEXT_FILE_BYTES")?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_after_reading_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.toml");
        std::fs::write(&path, vec![b'#'; 101]).unwrap();
        let err = read_bounded(&path, 100, "X").unwrap_err();
        assert!(err.to_string().contains("larger than 100 bytes"), "{err}");
        assert_eq!(read_bounded(&path, 101, "X").unwrap().len(), 101);
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_device_is_refused() {
        let err = read_text(Path::new("/dev/zero")).unwrap_err();
        assert!(err.to_string().contains("MAX_TEXT_FILE_BYTES"), "{err}");
    }

    #[test]
    fn non_utf8_says_where() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("latin1.txt");
        std::fs::write(&path, b"caf\xe9").unwrap();
        let err = read_text(&path).unwrap_err();
        assert!(err.to_string().contains("offset 3"), "{err}");
    }
}
