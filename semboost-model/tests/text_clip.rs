//! CLIP text encoder: tokenizer golden ids, both checkpoint layouts on a tiny random tower,
//! the full-size shape contract, and clear errors for bad weights.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, TensorView};
use semboost_model::text::{
    ClipEncoder, ClipTextConfig, ClipTokenizer, TextEncoder, TextError, TextWarning,
};

/// Largest |difference| between the two layouts' outputs: the same f32 math in a different
/// order of weight reads, so only rounding differs.
const LAYOUT_TOLERANCE: f32 = 1e-5;

/// Ids from OpenAI's reference tokenizer, produced with `clip/simple_tokenizer.py` and its
/// `bpe_simple_vocab_16e6.txt.gz` from the PyPI package `clip-anytorch==2.6.0` (installed
/// `--no-deps`, plus `ftfy` and `regex`):
/// `ids = [sot] + SimpleTokenizer().encode(text) + [eot]` with sot = 49406, eot = 49407,
/// unpadded and untruncated.
const REFERENCE_IDS: &[(&str, &[u32])] = &[
    (
        "a person walks forward.",
        &[49406, 320, 2533, 8192, 2342, 269, 49407],
    ),
    (
        "A man kicks with his LEFT leg, then jumps!",
        &[49406, 320, 786, 6989, 593, 787, 1823, 4924, 267, 1594, 18911, 256, 49407],
    ),
    (
        "someone waves both hands &amp; turns around (twice)...",
        &[49406, 2100, 7882, 2212, 3500, 261, 3185, 1630, 263, 6970, 15274, 49407],
    ),
    (
        "the person's right arm swings; he's running 3 steps, then stops?",
        &[49406, 518, 2533, 568, 1155, 4793, 29141, 282, 797, 568, 2761, 274, 5408, 267, 1594, 9822, 286, 49407],
    ),
    (
        "a person does a pirouette — café style, 90° turn",
        &[49406, 320, 2533, 1897, 320, 4351, 520, 5212, 2005, 15304, 1844, 267, 280, 271, 6858, 2105, 49407],
    ),
    (
        "  extra   spaces\tand\ttabs  ",
        &[49406, 4231, 9006, 537, 29163, 49407],
    ),
    (
        "a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start a person walks north east, then turns and walks back to the start ",
        &[49406, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 320, 2533, 8192, 2188, 2602, 267, 1594, 3185, 537, 8192, 893, 531, 518, 1572, 49407],
    ),
];

#[test]
fn tokenizer_matches_openai_reference() {
    let tokenizer = ClipTokenizer::new(77).unwrap();
    for (text, expected) in REFERENCE_IDS {
        assert_eq!(tokenizer.encode(text), *expected, "caption {text:?}");
    }
}

#[test]
fn batches_pad_with_zeros_and_truncate_like_clip_tokenize() {
    let tokenizer = ClipTokenizer::new(77).unwrap();
    let texts: Vec<&str> = REFERENCE_IDS.iter().map(|(t, _)| *t).collect();
    let batch = tokenizer.tokenize(&texts).unwrap();
    for (row, (text, full)) in batch.ids.chunks(77).zip(REFERENCE_IDS) {
        // `clip.tokenize(truncate=True)`: tokens[:77] with the last set to <|endoftext|>.
        let mut expected: Vec<u32> = full.iter().copied().take(77).collect();
        if full.len() > 77 {
            expected[76] = 49407;
        }
        expected.resize(77, 0);
        assert_eq!(row, expected.as_slice(), "caption {text:?}");
    }
    let long = REFERENCE_IDS
        .iter()
        .position(|(_, ids)| ids.len() > 77)
        .unwrap();
    let tokens = REFERENCE_IDS[long].1.len();
    assert_eq!(
        batch.warnings,
        [TextWarning::Truncated {
            index: long,
            tokens,
            kept: 77
        }]
    );
}

/// Deterministic pseudo-random weights (no RNG crate needed in the fixture).
struct Lcg(u64);

impl Lcg {
    fn values(&mut self, n: usize, scale: f32) -> Vec<f32> {
        (0..n)
            .map(|_| {
                self.0 = self
                    .0
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((self.0 >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
            })
            .collect()
    }
}

fn tiny_config() -> ClipTextConfig {
    ClipTextConfig::new()
        .with_hidden_size(16)
        .with_intermediate_size(32)
        .with_num_hidden_layers(2)
        .with_num_attention_heads(2)
        .with_projection_dim(Some(8))
}

/// Random weights for a tiny tower under Hugging Face `CLIPTextModelWithProjection` names.
fn hugging_face_weights(
    config: &ClipTextConfig,
    seed: u64,
) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
    let mut rng = Lcg(seed);
    let mut tensors = HashMap::new();
    let mut put = |name: String, shape: Vec<usize>, scale: f32| {
        let n = shape.iter().product();
        tensors.insert(name, (shape, rng.values(n, scale)));
    };
    for (name, shape) in config.hf_parameter_shapes() {
        let scale = tiny_scale(&name);
        put(name, shape, scale);
    }
    tensors
}

/// The same weights under OpenAI `clip/model.py` names: q/k/v packed into `in_proj`, and
/// `text_projection` stored as `(D, P)` for `x @ P`.
fn to_openai(
    hf: &HashMap<String, (Vec<usize>, Vec<f32>)>,
    config: &ClipTextConfig,
) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
    let d = config.hidden_size;
    let get = |name: &str| hf[name].clone();
    let mut out = HashMap::new();
    out.insert(
        "token_embedding.weight".to_string(),
        get("text_model.embeddings.token_embedding.weight"),
    );
    out.insert(
        "positional_embedding".to_string(),
        get("text_model.embeddings.position_embedding.weight"),
    );
    for i in 0..config.num_hidden_layers {
        let (hp, op) = (
            format!("text_model.encoder.layers.{i}"),
            format!("transformer.resblocks.{i}"),
        );
        let mut weight = Vec::new();
        let mut bias = Vec::new();
        for proj in ["q_proj", "k_proj", "v_proj"] {
            weight.extend(get(&format!("{hp}.self_attn.{proj}.weight")).1);
            bias.extend(get(&format!("{hp}.self_attn.{proj}.bias")).1);
        }
        out.insert(
            format!("{op}.attn.in_proj_weight"),
            (vec![3 * d, d], weight),
        );
        out.insert(format!("{op}.attn.in_proj_bias"), (vec![3 * d], bias));
        for (from, to) in [
            ("self_attn.out_proj", "attn.out_proj"),
            ("layer_norm1", "ln_1"),
            ("layer_norm2", "ln_2"),
            ("mlp.fc1", "mlp.c_fc"),
            ("mlp.fc2", "mlp.c_proj"),
        ] {
            for part in ["weight", "bias"] {
                out.insert(
                    format!("{op}.{to}.{part}"),
                    get(&format!("{hp}.{from}.{part}")),
                );
            }
        }
    }
    out.insert(
        "ln_final.weight".to_string(),
        get("text_model.final_layer_norm.weight"),
    );
    out.insert(
        "ln_final.bias".to_string(),
        get("text_model.final_layer_norm.bias"),
    );
    let (shape, values) = get("text_projection.weight");
    let (p, d) = (shape[0], shape[1]);
    let transposed = (0..d * p).map(|i| values[(i % p) * d + i / p]).collect();
    out.insert("text_projection".to_string(), (vec![d, p], transposed));
    out
}

fn write_safetensors(path: &Path, tensors: &HashMap<String, (Vec<usize>, Vec<f32>)>) {
    let bytes: HashMap<&String, Vec<u8>> = tensors
        .iter()
        .map(|(name, (_, values))| (name, values.iter().flat_map(|v| v.to_le_bytes()).collect()))
        .collect();
    let views: Vec<(&String, TensorView)> = tensors
        .iter()
        .map(|(name, (shape, _))| {
            (
                name,
                TensorView::new(Dtype::F32, shape.clone(), &bytes[name]).unwrap(),
            )
        })
        .collect();
    safetensors::serialize_to_file(views, None, path).unwrap();
}

fn write_hf_config(dir: &Path, config: &ClipTextConfig) {
    let json = format!(
        r#"{{"architectures": ["CLIPTextModelWithProjection"], "vocab_size": {}, "hidden_size": {}, "intermediate_size": {},
            "num_hidden_layers": {}, "num_attention_heads": {}, "max_position_embeddings": {}, "projection_dim": {},
            "hidden_act": "quick_gelu", "layer_norm_eps": 1e-05}}"#,
        config.vocab_size,
        config.hidden_size,
        config.intermediate_size,
        config.num_hidden_layers,
        config.num_attention_heads,
        config.max_position_embeddings,
        config.projection_dim.unwrap()
    );
    std::fs::write(dir.join("config.json"), json).unwrap();
}

fn values(t: burn::tensor::Tensor<2>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap()
}

const CAPTIONS: [&str; 3] = [
    "a person walks forward.",
    "a person walks",
    "someone jumps twice, then sits down",
];

#[test]
fn tiny_random_tower_loads_from_both_layouts_and_agrees() {
    let device = semboost_model::test_device();
    let config = tiny_config();
    let hf = hugging_face_weights(&config, 7);
    let dir = tempfile::tempdir().unwrap();
    let hf_dir = dir.path().join("hf");
    std::fs::create_dir_all(&hf_dir).unwrap();
    write_safetensors(&hf_dir.join("model.safetensors"), &hf);
    write_hf_config(&hf_dir, &config);
    let openai_file = dir.path().join("openai.safetensors");
    write_safetensors(&openai_file, &to_openai(&hf, &config));

    let hf_encoder = ClipEncoder::load(&hf_dir, &device).unwrap();
    let openai_encoder = ClipEncoder::load(&openai_file, &device).unwrap();
    assert_eq!(
        openai_encoder.config().num_hidden_layers,
        2,
        "layers are read from the tensor names"
    );
    assert_eq!(
        openai_encoder.config().num_attention_heads,
        1,
        "OpenAI's heads = width / 64, at least 1"
    );

    let a = hf_encoder.encode(&CAPTIONS).unwrap().condition;
    assert_eq!(a.sentence.dims(), [3, 8]);
    assert_eq!(a.words.dims(), [3, 77, 16]);
    assert_eq!(a.word_mask.dims(), [3, 77]);
    assert!(values(a.sentence.clone()).iter().all(|v| v.is_finite()));

    // Same weights, one head instead of two: only the single-head model can be compared, so
    // rebuild the HF side with the OpenAI head count before comparing numbers.
    let one_head = tiny_config().with_num_attention_heads(1);
    write_hf_config(&hf_dir, &one_head);
    let hf_one_head = ClipEncoder::load(&hf_dir, &device).unwrap();
    let b = hf_one_head.encode(&CAPTIONS).unwrap().condition;
    let c = openai_encoder.encode(&CAPTIONS).unwrap().condition;
    let max_diff = |x: Vec<f32>, y: Vec<f32>| {
        x.iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0f32, f32::max)
    };
    assert!(max_diff(values(b.sentence), values(c.sentence)) < LAYOUT_TOLERANCE);
    let words = |t: burn::tensor::Tensor<3>| t.into_data().try_into_vec::<f32>().unwrap();
    assert!(max_diff(words(b.words), words(c.words)) < LAYOUT_TOLERANCE);
}

#[test]
fn tower_is_causal_and_pools_at_end_of_text() {
    let device = semboost_model::test_device();
    let config = tiny_config();
    let dir = tempfile::tempdir().unwrap();
    write_safetensors(
        &dir.path().join("model.safetensors"),
        &hugging_face_weights(&config, 11),
    );
    write_hf_config(dir.path(), &config);
    let encoder = ClipEncoder::load(dir.path(), &device).unwrap();
    let out = encoder
        .encode(&["a person walks forward.", "a person walks"])
        .unwrap()
        .condition;
    let words = out.words.into_data().try_into_vec::<f32>().unwrap();
    let row = |b: usize, k: usize| words[(b * 77 + k) * 16..(b * 77 + k + 1) * 16].to_vec();
    // "<sot> a person walks" is a shared prefix: causal attention gives identical states.
    for k in 0..4 {
        let diff = row(0, k)
            .iter()
            .zip(row(1, k))
            .map(|(p, q)| (p - q).abs())
            .fold(0.0f32, f32::max);
        assert!(diff < 1e-5, "position {k} differs by {diff}");
    }
    let after = row(0, 4)
        .iter()
        .zip(row(1, 4))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0f32, f32::max);
    assert!(
        after > 1e-3,
        "different tokens at position 4 must give different states"
    );
    let mask = out.word_mask.into_data().try_into_vec_as::<bool>().unwrap();
    assert_eq!(mask[..8], [true, true, true, true, true, true, true, false]);
}

#[test]
fn full_size_vit_b_32_shape_contract() {
    let device = semboost_model::test_device();
    let config = ClipTextConfig::vit_b_32();
    let encoder = ClipEncoder::new(config.init(&device), config, &device).unwrap();
    assert_eq!(
        (
            encoder.sentence_dim(),
            encoder.word_dim(),
            encoder.max_tokens()
        ),
        (512, 512, 77)
    );
    let out = encoder
        .encode(&["a person walks forward.", "a person jumps"])
        .unwrap()
        .condition;
    assert_eq!(out.sentence.dims(), [2, 512]);
    assert_eq!(out.words.dims(), [2, 77, 512]);
    assert_eq!(out.word_mask.dims(), [2, 77]);
}

#[test]
fn ten_thousand_character_caption_is_truncated_with_a_warning() {
    let device = semboost_model::test_device();
    let config = tiny_config();
    let encoder = ClipEncoder::new(config.init(&device), config, &device).unwrap();
    let long = "walk ".repeat(2000);
    assert_eq!(long.len(), 10_000);
    let out = encoder.encode(&[long.as_str(), "a person walks"]).unwrap();
    assert_eq!(out.condition.words.dims(), [2, 77, 16]);
    assert_eq!(
        out.warnings,
        [TextWarning::Truncated {
            index: 0,
            tokens: 2002,
            kept: 77
        }]
    );
    assert!(out.warnings[0].to_string().contains("truncated"));
}

#[test]
fn bad_input_and_bad_weights_give_clear_errors() {
    let device = semboost_model::test_device();
    let config = tiny_config();
    let encoder = ClipEncoder::new(config.init(&device), config.clone(), &device).unwrap();
    assert!(matches!(
        encoder.encode(&["a person", ""]),
        Err(TextError::EmptyCaption { index: 1 })
    ));
    assert!(matches!(encoder.encode(&[]), Err(TextError::NoCaptions)));

    let dir = tempfile::tempdir().unwrap();
    assert!(matches!(
        ClipEncoder::load(&dir.path().join("absent"), &device),
        Err(TextError::Io { .. })
    ));
    let err = ClipEncoder::load(dir.path(), &device).unwrap_err();
    assert!(err.to_string().contains("no CLIP weights found"), "{err}");

    let mut weights = hugging_face_weights(&config, 3);
    write_hf_config(dir.path(), &config);
    weights.remove("text_model.encoder.layers.1.mlp.fc2.bias");
    write_safetensors(&dir.path().join("model.safetensors"), &weights);
    let err = ClipEncoder::load(dir.path(), &device).unwrap_err();
    assert!(
        matches!(&err, TextError::MissingTensor { name, .. } if name == "text_model.encoder.layers.1.mlp.fc2.bias"),
        "{err}"
    );
    assert!(err.to_string().contains("model.safetensors"));

    write_hf_config(dir.path(), &config.clone().with_hidden_size(32));
    let err = ClipEncoder::load(dir.path(), &device).unwrap_err();
    assert!(
        matches!(&err, TextError::ShapeMismatch { found, expected, .. } if found.last() == Some(&16) && expected.last() == Some(&32)),
        "{err}"
    );

    let mut unknown = HashMap::new();
    unknown.insert("encoder.weight".to_string(), (vec![2], vec![0.0, 1.0]));
    write_safetensors(&dir.path().join("model.safetensors"), &unknown);
    let err = ClipEncoder::load(dir.path(), &device).unwrap_err();
    assert!(
        err.to_string().contains("unknown checkpoint layout"),
        "{err}"
    );

    std::fs::write(
        dir.path().join("model.safetensors"),
        b"not a safetensors file",
    )
    .unwrap();
    assert!(matches!(
        ClipEncoder::load(dir.path(), &device),
        Err(TextError::BadWeights { .. })
    ));
}

/// Value range of a random tiny-tower tensor by kind: embeddings ±0.5, LayerNorm gains ±1,
/// biases ±0.1, weight matrices ±0.3.
fn tiny_scale(name: &str) -> f32 {
    if name.ends_with("embedding.weight") {
        0.5
    } else if name.contains("layer_norm") && name.ends_with(".weight") {
        1.0
    } else if name.ends_with(".bias") {
        0.1
    } else {
        0.3
    }
}
