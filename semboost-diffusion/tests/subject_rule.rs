//! `[text] canonical_subjects` (semboost_model::text::subject) and the checkpoint's
//! `tokenizer.json` must agree: a mismatch is an error naming the file, and a checkpoint whose
//! tokenizer carries the rule reads "somebody" as "a person".

use std::path::Path;

use semboost_diffusion::LoadedModel;
use semboost_model::text::subject::caption_normalizer;

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");

/// A copy of the shipped model with `canonical_subjects` set to `in_config` in config.toml and
/// the subject rule in tokenizer.json when `in_tokenizer` (plain `Lowercase` otherwise).
fn demo_copy(in_config: bool, in_tokenizer: bool) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(DEMO).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.path().join(path.file_name().unwrap())).unwrap();
    }
    let config_path = dir.path().join("config.toml");
    let mut config: toml::Table = std::fs::read_to_string(&config_path)
        .unwrap()
        .parse()
        .unwrap();
    let text = config["text"].as_table_mut().unwrap();
    text.insert("canonical_subjects".into(), toml::Value::Boolean(in_config));
    std::fs::write(&config_path, toml::to_string(&config).unwrap()).unwrap();
    let path = dir.path().join("tokenizer.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json["normalizer"] = serde_json::to_value(caption_normalizer(in_tokenizer).unwrap()).unwrap();
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    dir
}

fn load(dir: &Path) -> Result<LoadedModel, String> {
    LoadedModel::load(dir, &semboost_model::test_device()).map_err(|e| e.to_string())
}

#[test]
fn a_tokenizer_that_disagrees_with_config_toml_is_refused() {
    for (in_config, in_tokenizer) in [(true, false), (false, true)] {
        let dir = demo_copy(in_config, in_tokenizer);
        let message = load(dir.path()).expect_err("a mismatch must not load");
        assert!(
            message.contains("tokenizer.json") && message.contains("canonical_subjects"),
            "{message}"
        );
    }
}

#[test]
fn a_checkpoint_with_the_rule_reads_somebody_as_a_person() {
    // The shipped model (stage 10) is trained with the rule.
    let shipped = load(Path::new(DEMO)).unwrap();
    assert!(shipped.config.text.canonical_subjects);
    assert!(shipped.tokenizer.canonicalizes_subjects());
    let ids = |text| shipped.tokenizer.encode(text).unwrap();
    assert_eq!(ids("Somebody hops"), ids("a person hops"));
    assert_eq!(ids("the woman sits down"), ids("the person sits down"));
    // Without it (both files agreeing) the subjects stay apart.
    let dir = demo_copy(false, false);
    let plain = load(dir.path()).expect("config and tokenizer agree");
    assert!(!plain.tokenizer.canonicalizes_subjects());
    let plain_ids = |text| plain.tokenizer.encode(text).unwrap();
    assert_ne!(plain_ids("Somebody hops"), plain_ids("a person hops"));
}
