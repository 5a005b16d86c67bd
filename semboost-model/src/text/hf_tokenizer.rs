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
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| TextError::tokenizer(Some(path), format!("not valid JSON: {e}")))?;
    check_templates(&value).map_err(|m| TextError::tokenizer(Some(path), m))?;
    json.parse()
        .map_err(|e| TextError::tokenizer(Some(path), e))
}

/// Every special token a `TemplateProcessing` post-processor (also inside a `Sequence`) places
/// must be among its `special_tokens`: `tokenizers` checks that in its builder but not when
/// deserializing, and then panics (`no entry found for key`) on the first encode.
fn check_templates(tokenizer: &serde_json::Value) -> Result<(), String> {
    let mut pending: Vec<&serde_json::Value> =
        tokenizer.get("post_processor").into_iter().collect();
    while let Some(processor) = pending.pop() {
        match processor.get("type").and_then(|t| t.as_str()) {
            Some("Sequence") => {
                let inner = processor.get("processors").and_then(|p| p.as_array());
                pending.extend(inner.into_iter().flatten());
            }
            Some("TemplateProcessing") => {
                let special = processor.get("special_tokens").and_then(|s| s.as_object());
                for template in ["single", "pair"] {
                    let pieces = processor.get(template).and_then(|p| p.as_array());
                    for piece in pieces.into_iter().flatten() {
                        let id = piece
                            .get("SpecialToken")
                            .and_then(|t| t.get("id"))
                            .and_then(|id| id.as_str());
                        if let Some(id) =
                            id.filter(|id| !special.is_some_and(|s| s.contains_key(*id)))
                        {
                            return Err(format!(
                                "post_processor template `{template}` places special token {id:?}, \
                                 which its special_tokens do not define"
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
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

    /// Fuzzing found it: a template placing a special token its `special_tokens` lack loaded
    /// and then panicked inside `tokenizers` on the first encode.
    #[test]
    fn template_with_an_undefined_special_token_is_an_error() {
        let template = |id: &str| {
            format!(
                "{{\"post_processor\": {{\"type\": \"Sequence\", \"processors\": [{{\
                 \"type\": \"TemplateProcessing\", \"single\": [{{\"SpecialToken\": \
                 {{\"id\": \"{id}\", \"type_id\": 0}}}}], \"pair\": [], \"special_tokens\": \
                 {{\"[CLS]\": {{\"id\": \"[CLS]\", \"ids\": [2], \"tokens\": [\"[CLS]\"]}}}}}}]}}}}"
            )
        };
        let value = |id| serde_json::from_str(&template(id)).unwrap();
        assert_eq!(check_templates(&value("[CLS]")), Ok(()));
        let err = parse_tokenizer_json(&template("[CL,S]"), Path::new("t.json")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "tokenizer t.json: post_processor template `single` places special token \"[CL,S]\", \
             which its special_tokens do not define"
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
