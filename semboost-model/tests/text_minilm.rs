//! all-MiniLM-L6-v2 with the real weights (skipped, with a notice, when they are absent, and
//! a failure then under `SEMBOOST_NO_SKIP=1`, as in CI):
//! sentence-transformers' cosine similarities, the Python tokenizer's ids, mask handling,
//! truncation and clear errors.
//!
//! Fetch the weights with `scripts/fetch-minilm.sh`; the directory is `$SEMBOOST_MINILM_DIR`,
//! defaulting to `~/.cache/semboost-minilm`.

use std::path::{Path, PathBuf};

use burn::tensor::Tensor;
use semboost_model::text::{
    MiniLmEncoder, TextEncoder, TextError, TextWarning, MINILM_DEFAULT_TOKENS,
};

/// The acceptance criterion: equal to sentence-transformers' printed values to 3 decimals.
const COSINE_TOLERANCE: f64 = 5e-4;

/// Pooled embeddings must not depend on how much padding follows the caption.
const PADDING_TOLERANCE: f32 = 1e-4;

/// Token ids from the Python `tokenizers` package (0.23.3) on the same `tokenizer.json`:
/// `t = Tokenizer.from_file(dir + "/tokenizer.json"); t.no_padding(); t.no_truncation();
/// t.encode(text).ids` (special tokens included, so `[CLS] … [SEP]`).
const REFERENCE_IDS: &[(&str, &[u32])] = &[
    (
        "The weather is lovely today.",
        &[101, 1996, 4633, 2003, 8403, 2651, 1012, 102],
    ),
    (
        "It's so sunny outside!",
        &[101, 2009, 1005, 1055, 2061, 11559, 2648, 999, 102],
    ),
    (
        "He drove to the stadium.",
        &[101, 2002, 5225, 2000, 1996, 3346, 1012, 102],
    ),
    (
        "A person walks counter-clockwise, then jumps over 2 obstacles.",
        &[
            101, 1037, 2711, 7365, 4675, 1011, 22839, 1010, 2059, 14523, 2058, 1016, 15314, 1012,
            102,
        ],
    ),
    (
        "Café naïve résumé — unbelievably xylophonist",
        &[
            101, 7668, 15743, 13746, 1517, 4895, 8671, 2666, 3567, 6321, 1060, 8516, 7361, 8747,
            2923, 102,
        ],
    ),
];

/// `.ci/run` sets this to 1 after fetching the weights: a missing-weights skip is then a
/// failure, so CI cannot report these tests as passed without running them.
const NO_SKIP_ENV: &str = "SEMBOOST_NO_SKIP";

fn minilm_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("SEMBOOST_MINILM_DIR")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|home| Path::new(&home).join(".cache/semboost-minilm"))
        })?;
    if dir.join("model.safetensors").is_file() {
        Some(dir)
    } else if std::env::var_os(NO_SKIP_ENV).is_some_and(|v| v == "1") {
        panic!(
            "{NO_SKIP_ENV}=1 but there are no MiniLM weights in {} (run scripts/fetch-minilm.sh or set SEMBOOST_MINILM_DIR)",
            dir.display()
        );
    } else {
        eprintln!(
            "NOTICE: skipping MiniLM test: no weights in {} (run scripts/fetch-minilm.sh or set SEMBOOST_MINILM_DIR)",
            dir.display()
        );
        None
    }
}

fn cosine(a: &[f32], b: &[f32]) -> f64 {
    let dot: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from(*x) * f64::from(*y))
        .sum();
    let norm = |v: &[f32]| v.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    dot / (norm(a) * norm(b))
}

fn rows(t: Tensor<2>) -> Vec<Vec<f32>> {
    let [_, width] = t.dims();
    t.into_data()
        .try_into_vec::<f32>()
        .unwrap()
        .chunks(width)
        .map(<[f32]>::to_vec)
        .collect()
}

#[test]
fn cosines_match_sentence_transformers() {
    let Some(dir) = minilm_dir() else { return };
    let encoder =
        MiniLmEncoder::load(&dir, MINILM_DEFAULT_TOKENS, &semboost_model::test_device()).unwrap();
    let texts = [
        "The weather is lovely today.",
        "It's so sunny outside!",
        "He drove to the stadium.",
    ];
    let out = encoder.encode(&texts).unwrap();
    assert_eq!(out.condition.sentence.dims(), [3, 384]);
    assert_eq!(out.condition.words.dims(), [3, 128, 384]);
    assert!(out.warnings.is_empty());
    let e = rows(out.condition.sentence);
    // sentence-transformers' model-card example: similarity of the first sentence with the
    // other two, and of the second with the third.
    for (a, b, expected) in [(0, 1, 0.6660), (0, 2, 0.1046), (1, 2, 0.1411)] {
        let got = cosine(&e[a], &e[b]);
        eprintln!("cos({a}, {b}) = {got:.5} (sentence-transformers: {expected})");
        assert!(
            (got - expected).abs() < COSINE_TOLERANCE,
            "cos({a}, {b}) = {got:.4}, expected {expected}"
        );
    }
}

#[test]
fn token_ids_match_the_python_tokenizer() {
    let Some(dir) = minilm_dir() else { return };
    let encoder =
        MiniLmEncoder::load(&dir, MINILM_DEFAULT_TOKENS, &semboost_model::test_device()).unwrap();
    let texts: Vec<&str> = REFERENCE_IDS.iter().map(|(t, _)| *t).collect();
    let batch = encoder.tokenize(&texts).unwrap();
    for ((row, mask), (text, expected)) in batch
        .ids
        .chunks(batch.len)
        .zip(batch.mask.chunks(batch.len))
        .zip(REFERENCE_IDS)
    {
        assert_eq!(&row[..expected.len()], *expected, "caption {text:?}");
        assert!(
            row[expected.len()..].iter().all(|&id| id == 0),
            "padding is [PAD] = 0"
        );
        assert_eq!(mask.iter().filter(|m| **m).count(), expected.len());
    }
}

#[test]
fn padding_length_does_not_change_the_embedding() {
    let Some(dir) = minilm_dir() else { return };
    let device = semboost_model::test_device();
    let long = MiniLmEncoder::load(&dir, MINILM_DEFAULT_TOKENS, &device).unwrap();
    let short = MiniLmEncoder::load(&dir, 16, &device).unwrap();
    let texts = ["a person walks forward and then turns left.", "jump"];
    let a = rows(long.encode(&texts).unwrap().condition.sentence);
    let b = rows(short.encode(&texts).unwrap().condition.sentence);
    let diff = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    assert!(diff < PADDING_TOLERANCE, "max difference {diff}");
}

#[test]
fn long_captions_truncate_and_bad_input_is_rejected() {
    let Some(dir) = minilm_dir() else { return };
    let device = semboost_model::test_device();
    let encoder = MiniLmEncoder::load(&dir, MINILM_DEFAULT_TOKENS, &device).unwrap();
    let long = "walk ".repeat(2000);
    let out = encoder.encode(&[long.as_str()]).unwrap();
    assert_eq!(out.condition.words.dims(), [1, 128, 384]);
    assert_eq!(
        out.warnings,
        [TextWarning::Truncated {
            index: 0,
            tokens: 2002,
            kept: 128
        }]
    );
    let ids = encoder.tokenize(&[long.as_str()]).unwrap().ids;
    assert_eq!(
        (ids[0], ids[127]),
        (101, 102),
        "[CLS] first, [SEP] kept at the end"
    );
    assert!(matches!(
        encoder.encode(&[" "]),
        Err(TextError::EmptyCaption { index: 0 })
    ));
    assert!(matches!(
        MiniLmEncoder::load(&dir, 513, &device),
        Err(TextError::InvalidConfig(_))
    ));
}

#[test]
fn mismatched_config_or_missing_files_are_named() {
    let Some(dir) = minilm_dir() else { return };
    let device = semboost_model::test_device();
    let scratch = tempfile::tempdir().unwrap();
    let link =
        |name: &str| std::os::unix::fs::symlink(dir.join(name), scratch.path().join(name)).unwrap();
    // No config.json yet.
    let err = MiniLmEncoder::load(scratch.path(), 128, &device).unwrap_err();
    assert!(
        matches!(&err, TextError::Io { path, .. } if path.ends_with("config.json")),
        "{err}"
    );

    let config = std::fs::read_to_string(dir.join("config.json")).unwrap();
    let wrong = config.replace("\"intermediate_size\": 1536", "\"intermediate_size\": 1024");
    assert_ne!(wrong, config);
    std::fs::write(scratch.path().join("config.json"), wrong).unwrap();
    link("tokenizer.json");
    link("model.safetensors");
    let err = MiniLmEncoder::load(scratch.path(), 128, &device).unwrap_err();
    assert!(
        matches!(&err, TextError::ShapeMismatch { name, found, expected, .. }
            if name == "encoder.layer.0.intermediate.dense.weight" && found == &[1536, 384] && expected == &[1024, 384]),
        "{err}"
    );

    std::fs::write(scratch.path().join("config.json"), config).unwrap();
    std::fs::remove_file(scratch.path().join("tokenizer.json")).unwrap();
    std::fs::write(
        scratch.path().join("tokenizer.json"),
        b"{\"version\": \xff}",
    )
    .unwrap();
    let err = MiniLmEncoder::load(scratch.path(), 128, &device).unwrap_err();
    assert!(
        matches!(err, TextError::NotUtf8 { offset: 12, .. }),
        "{err}"
    );
}
