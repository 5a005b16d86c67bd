//! The learned text encoder: it trains (loss drops at unit size), saves and loads its
//! checkpoint files, truncates long captions with a warning and rejects mismatched files.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Tensor, TensorData};
use semboost_model::text::{
    CaptionTokenizer, CaptionTokenizerConfig, LearnedEncoder, LearnedTextConfig, LearnedTextModel,
    TextEncoder, TextError, TextWarning,
};

const CAPTIONS: [&str; 4] = [
    "a person walks forward",
    "a person jumps up",
    "someone turns left slowly",
    "a man sits down",
];

/// Training steps and the fraction of the first loss the last must fall below: a 2-layer,
/// 16-wide model fits four captions' targets far better than this within 60 Adam steps.
const STEPS: usize = 60;
const LOSS_DROP: f32 = 0.2;

fn tiny_config() -> LearnedTextConfig {
    // vocab_size is replaced by the tokenizer's.
    LearnedTextConfig::new(0)
        .with_d_model(16)
        .with_n_heads(2)
        .with_n_layers(2)
        .with_d_ff(32)
        .with_max_tokens(8)
}

fn tokenizer() -> CaptionTokenizer {
    CaptionTokenizer::train(&CAPTIONS, &CaptionTokenizerConfig::new()).unwrap()
}

/// The text encoder plus a linear probe, trained together as the denoiser would be.
#[derive(Module, Debug)]
struct Probe {
    text: LearnedTextModel,
    head: Linear,
}

#[test]
fn encoder_trains_jointly_with_a_head() {
    let device = semboost_model::test_device().autodiff();
    let encoder =
        LearnedEncoder::new(tokenizer(), tiny_config().with_dropout(0.0), &device).unwrap();
    let batch = encoder.tokenize(&CAPTIONS).unwrap();
    let mut probe = Probe {
        text: encoder.model,
        head: LinearConfig::new(16, 2).init(&device),
    };
    let targets = Tensor::<2>::from_data(
        TensorData::new(vec![1.0f32, -1.0, -1.0, 1.0, 0.5, 0.5, -0.5, -0.5], [4, 2]),
        &device,
    );
    let mut optimizer = AdamConfig::new().init();
    let mut losses = Vec::new();
    for _ in 0..STEPS {
        let condition = probe.text.forward_batch(&batch);
        let loss = (probe.head.forward(condition.sentence) - targets.clone())
            .square()
            .mean();
        losses.push(loss.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.backward(), &probe);
        probe = optimizer.step(1e-2, probe, grads);
    }
    let (first, last) = (losses[0], losses[STEPS - 1]);
    assert!(last < LOSS_DROP * first, "loss {first} → {last}");
}

#[test]
fn outputs_follow_the_shape_contract_and_long_captions_truncate() {
    let device = semboost_model::test_device();
    let encoder = LearnedEncoder::new(tokenizer(), tiny_config(), &device).unwrap();
    // Just under the caption limit (MAX_CAPTION_CHARS): long but accepted, then truncated.
    let long = "a person walks forward ".repeat(434);
    assert!(long.len() > 9_900 && long.len() <= semboost_motion::limits::MAX_CAPTION_CHARS);
    let out = encoder.encode(&["a person walks", long.as_str()]).unwrap();
    let too_long = format!("{long}{long}");
    semboost_motion::assert_err!(
        encoder.encode(&[too_long.as_str()]),
        Err(semboost_model::text::TextError::CaptionTooLong { index: 0, .. })
    );
    assert_eq!(out.condition.sentence.dims(), [2, 16]);
    assert_eq!(out.condition.words.dims(), [2, 8, 16]);
    let mask = out
        .condition
        .word_mask
        .into_data()
        .try_into_vec_as::<bool>()
        .unwrap();
    assert_eq!(
        mask[..8],
        [true, true, true, false, false, false, false, false]
    );
    assert!(mask[8..].iter().all(|m| *m));
    assert_eq!(
        out.warnings,
        [TextWarning::Truncated {
            index: 1,
            tokens: 4 * 434,
            kept: 8
        }]
    );
    assert!(matches!(
        encoder.encode(&["a person", "\n"]),
        Err(TextError::EmptyCaption { index: 1 })
    ));
}

#[test]
fn checkpoint_round_trips_and_mismatches_are_rejected() {
    let device = semboost_model::test_device();
    let encoder = LearnedEncoder::new(tokenizer(), tiny_config(), &device).unwrap();
    let dir = tempfile::tempdir().unwrap();
    encoder.save(dir.path()).unwrap();
    let loaded = LearnedEncoder::load(dir.path(), &device).unwrap();
    let sentence = |e: &LearnedEncoder| e.encode(&CAPTIONS).unwrap().condition.sentence.into_data();
    // Weights are stored as f32 and read back as f32: the same computation, bit for bit.
    assert_eq!(
        sentence(&encoder).try_to_vec::<f32>().unwrap(),
        sentence(&loaded).try_to_vec::<f32>().unwrap()
    );

    let config_path = dir.path().join("text_encoder.json");
    let json = std::fs::read_to_string(&config_path).unwrap();
    let wider = json.replace("\"d_model\": 16", "\"d_model\": 32");
    assert_ne!(wider, json);
    std::fs::write(&config_path, wider).unwrap();
    let err = LearnedEncoder::load(dir.path(), &device).unwrap_err();
    assert!(
        matches!(err, TextError::BadWeights { .. })
            && err.to_string().contains("text_encoder.safetensors"),
        "{err}"
    );

    let vocab = tokenizer().vocab_size();
    std::fs::write(
        &config_path,
        json.replace(&format!("\"vocab_size\": {vocab}"), "\"vocab_size\": 3"),
    )
    .unwrap();
    let err = LearnedEncoder::load(dir.path(), &device).unwrap_err();
    assert!(
        matches!(err, TextError::BadConfig { .. }) && err.to_string().contains("vocab_size"),
        "{err}"
    );

    std::fs::write(&config_path, json).unwrap();
    std::fs::remove_file(dir.path().join("text_encoder.safetensors")).unwrap();
    assert!(matches!(
        LearnedEncoder::load(dir.path(), &device),
        Err(TextError::Io { .. })
    ));
}
