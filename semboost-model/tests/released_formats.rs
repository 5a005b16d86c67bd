//! The released models' file formats (issue #16), on the small files of `testdata/released`
//! that `benches/reference/make_released_fixtures.py` wrote with PyTorch and OpenAI's code:
//! CLIP from a TorchScript archive and from a `torch.save` state dict against what
//! `clip.load(jit=False)` computes, and every denoiser container / attention layout against the
//! reference fixtures' outputs.

use std::path::{Path, PathBuf};

use semboost_model::import::WeightMap;
use semboost_model::reference::Fixture;
use semboost_model::text::{ClipEncoder, TextEncoder};
use semboost_model::ModelError;

/// The fixtures README's recommended tolerance (f32 spread ≤ 3.3e-6, ×4 through guidance).
const TOLERANCE: f32 = 1e-4;

fn released(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../testdata/released")
        .join(path)
}

fn reference(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../testdata/reference/denoisers")
        .join(name)
}

fn expected_clip() -> (Vec<String>, Vec<f32>, Vec<f32>) {
    let captions: Vec<String> =
        serde_json::from_str(&std::fs::read_to_string(released("clip/captions.json")).unwrap())
            .unwrap();
    let bytes = std::fs::read(released("clip/expected.safetensors")).unwrap();
    let file = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let floats = |name: &str| -> Vec<f32> {
        file.tensor(name)
            .unwrap()
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect()
    };
    (captions, floats("sentence"), floats("words"))
}

fn max_abs(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, |m, d| if d.is_nan() || d > m { d } else { m })
}

fn check_clip_against_openai(file: &str) {
    let device = semboost_model::test_device();
    let encoder =
        ClipEncoder::load(&released(file), &device).unwrap_or_else(|e| panic!("{file}: {e}"));
    // Sizes come from the weights, as clip.model.build_model infers them.
    let config = encoder.config();
    assert_eq!(config.hidden_size, 64, "{file}: width");
    assert_eq!(config.num_hidden_layers, 2, "{file}: layers");
    assert_eq!(config.num_attention_heads, 1, "{file}: heads = width / 64");
    assert_eq!(config.max_position_embeddings, 77, "{file}: context");
    assert_eq!(config.projection_dim, Some(64), "{file}: embed dim");
    let (captions, sentence, words) = expected_clip();
    // semboost refuses an empty caption (clip.tokenize accepts it): compare the others.
    let texts: Vec<&str> = captions
        .iter()
        .map(String::as_str)
        .take_while(|c| !c.is_empty())
        .collect();
    assert!(texts.len() >= 2, "the fixture's non-empty captions");
    let (sentence, words) = (
        &sentence[..texts.len() * 64],
        &words[..texts.len() * 77 * 64],
    );
    let encoded = encoder.encode(&texts).unwrap();
    let got_sentence = encoded
        .condition
        .sentence
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let got_words = encoded
        .condition
        .words
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let (es, ew) = (max_abs(&got_sentence, sentence), max_abs(&got_words, words));
    eprintln!("{file}: sentence {es:.2e}, all 77 word rows {ew:.2e}");
    assert!(
        es <= TOLERANCE && ew <= TOLERANCE,
        "{file}: sentence {es}, words {ew}"
    );
}

#[test]
fn clip_from_openai_torchscript_archive_equals_clip_load() {
    check_clip_against_openai("clip/tiny_vit.pt");
}

#[test]
fn clip_from_a_torch_save_state_dict_equals_clip_load() {
    check_clip_against_openai("clip/tiny_state_dict.pt");
}

fn check_fixture_from(fixture: &str, weights: &str) {
    let device = semboost_model::test_device();
    let fixture = Fixture::open(&reference(fixture)).unwrap();
    let model = fixture
        .load_model_from(&released(weights), &device)
        .unwrap_or_else(|e| panic!("{weights}: {e}"));
    let errors = fixture.max_abs_errors(&model, &device).unwrap();
    assert!(
        errors.len() >= 3,
        "{weights}: every case's cond/uncond/guided"
    );
    for (name, err) in errors {
        eprintln!("{weights} {name}: max abs err {err:.2e}");
        assert!(err <= TOLERANCE, "{weights} {name}: {err}");
    }
}

#[test]
fn semanticboost_ema_container_with_tables_and_clip_keys_reproduces_camd() {
    check_fixture_from("camd", "denoisers/camd_ema.pth");
}

#[test]
fn semanticboost_packed_attention_reproduces_ncamd() {
    check_fixture_from("ncamd", "denoisers/ncamd_packed.pth");
}

#[test]
fn mdm_bare_state_dict_reproduces_mdm() {
    check_fixture_from("mdm", "denoisers/mdm_bare.pt");
}

#[test]
fn mdm_ema_container_loads_model_avg_not_model() {
    // `model` holds the weights + 0.5: picking it would miss the outputs by far more than 1e-4.
    check_fixture_from("mdm", "denoisers/mdm_ema.pt");
}

#[test]
fn mdm_legacy_non_zip_torch_save_reproduces_mdm() {
    check_fixture_from("mdm", "denoisers/mdm_legacy.pt");
}

#[test]
fn a_pickle_without_tensors_is_an_error_naming_the_file() {
    let path = released("denoisers/empty.pt");
    let err = WeightMap::open(&path).unwrap_err();
    assert!(
        matches!(&err, ModelError::Format { path: p, message } if p == &path && message.contains("no float tensors")),
        "{err}"
    );
}

#[test]
fn truncated_and_non_torch_files_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read(released("denoisers/camd_ema.pth")).unwrap();
    let truncated = dir.path().join("truncated.pth");
    std::fs::write(&truncated, &full[..full.len() / 2]).unwrap();
    let garbage = dir.path().join("garbage.pt");
    std::fs::write(&garbage, b"this is not a torch file at all").unwrap();
    let archive = std::fs::read(released("clip/tiny_vit.pt")).unwrap();
    let cut_archive = dir.path().join("cut_vit.pt");
    std::fs::write(&cut_archive, &archive[..archive.len() - 4096]).unwrap();
    for path in [&truncated, &garbage, &cut_archive] {
        match WeightMap::open(path) {
            Err(ModelError::Format { path: p, message }) => {
                assert_eq!(&p, path);
                eprintln!("{}: {message}", path.display());
            }
            other => panic!("{}: expected a format error, got {other:?}", path.display()),
        }
        let clip = ClipEncoder::load(path, &semboost_model::test_device()).unwrap_err();
        assert!(
            clip.to_string().contains(&path.display().to_string()),
            "{clip}"
        );
    }
}

#[test]
fn weights_of_the_other_mode_list_missing_and_unused_names() {
    let device = semboost_model::test_device();
    let ncamd = Fixture::open(&reference("ncamd")).unwrap();
    let err = ncamd
        .load_model_from(&released("denoisers/camd_ema.pth"), &device)
        .unwrap_err();
    match err {
        ModelError::KeyMismatch { missing, .. } => {
            assert!(
                missing.iter().any(|n| n.starts_with("condition_compress.")),
                "{missing:?}"
            );
        }
        ModelError::ShapeMismatch { name, .. } => {
            // camd and ncamd share names; the conv encoder's biases or norms differ in shape.
            assert!(!name.is_empty());
        }
        other => panic!("expected a key or shape mismatch, got {other}"),
    }
}
