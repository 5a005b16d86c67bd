//! Hugging Face `tokenizer.json` files through the `tokenizers` crate.
//!
//! Encoders pad and truncate themselves ([`TokenBatch::from_rows`]) so the shipped file's own
//! padding (all-MiniLM-L6-v2 pads to 128) cannot leak into the sequence length.

use std::path::Path;

use tokenizers::Tokenizer;

use super::caption::{read_utf8, TokenBatch};
use super::TextError;

/// Loads `tokenizer.json`, with its own padding and truncation switched off.
pub fn load_tokenizer(path: &Path) -> Result<Tokenizer, TextError> {
    let json = read_utf8(path)?;
    let mut tokenizer = parse_tokenizer_json(&json, path)?;
    tokenizer.with_padding(None);
    tokenizer
        .with_truncation(None)
        .map_err(|e| TextError::tokenizer(Some(path), e))?;
    Ok(tokenizer)
}

/// Parses the text of a `tokenizer.json` (read from `path`, which errors name).
///
/// The JSON is parsed once on its own first: `tokenizers` 0.22 panics (`expect("Helper")` in its
/// decoder deserializer) instead of erroring when the `"decoder"` value is malformed JSON or
/// nests deeper than serde_json's recursion limit (128). A `Value` (unlike `IgnoredAny`, which
/// skips without counting depth) hits both errors here, so `tokenizers` never meets them.
pub(crate) fn parse_tokenizer_json(json: &str, path: &Path) -> Result<Tokenizer, TextError> {
    serde_json::from_str::<serde_json::Value>(json)
        .map_err(|e| TextError::tokenizer(Some(path), format!("not valid JSON: {e}")))?;
    json.parse()
        .map_err(|e| TextError::tokenizer(Some(path), e))
}

/// Tokenizes each caption (with the file's special tokens, e.g. BERT's `[CLS] … [SEP]`) and
/// pads the batch to `len` with `pad_id`; a too-long caption keeps its last `keep_last` tokens.
pub fn tokenize_batch(
    tokenizer: &Tokenizer,
    texts: &[&str],
    len: usize,
    pad_id: u32,
    keep_last: usize,
) -> Result<TokenBatch, TextError> {
    let rows = texts
        .iter()
        .map(|text| {
            tokenizer
                .encode(*text, true)
                .map(|encoding| encoding.get_ids().to_vec())
                .map_err(|e| TextError::tokenizer(None, e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TokenBatch::from_rows(rows, len, pad_id, keep_last))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fuzzing found it: a syntax error inside the `"decoder"` value panicked inside
    /// `tokenizers`; it is a typed error naming the file and the position.
    #[test]
    fn malformed_decoder_json_is_an_error_not_a_panic() {
        let path = Path::new("tokenizer.json");
        let json = "{\"decoder\": {\"type\": \"WordPiece\", \"prefix\": \"#\u{1}#\"}}";
        let err = parse_tokenizer_json(json, path).unwrap_err();
        assert_eq!(
            err.to_string(),
            "tokenizer tokenizer.json: not valid JSON: control character (\\u0000-\\u001F) \
             found while parsing a string at line 1 column 47"
        );
    }

    #[test]
    fn deep_nesting_is_an_error() {
        // 100 000 nested arrays where tokenizers buffers an untagged enum: serde_json's depth
        // limit, not the stack, ends it.
        let depth = 100_000;
        let json = format!(
            "{{\"decoder\": {}{}}}",
            "[".repeat(depth),
            "]".repeat(depth)
        );
        let err = parse_tokenizer_json(&json, Path::new("t.json")).unwrap_err();
        assert!(
            err.to_string().contains("recursion limit exceeded"),
            "{err}"
        );
    }
}
