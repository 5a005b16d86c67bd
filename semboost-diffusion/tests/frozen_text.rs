//! Frozen pretrained text encoders in training (`[text] kind = "clip"`, paper §3.2 / MDM): the
//! encoder is not part of the trained module (no gradients, not in the optimiser), embeddings
//! are cached per caption, the checkpoint records kind and weights path (no tokenizer), loading
//! rebuilds the encoder from there, and missing weights are a clear error. Uses a tiny random
//! CLIP tower written as a Hugging Face safetensors directory (no downloads).

mod common;

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use burn::module::Module;
use burn::tensor::Device;
use common::TINY_CAMD_MODEL;
use safetensors::tensor::{Dtype, TensorView};
use semboost_diffusion::checkpoint::{
    load_frozen_encoder, save_checkpoint, CheckpointMeta, ExperimentConfig, FrozenConditioner,
    TextConditioner, TextDenoiser, CONFIG_FILE, TOKENIZER_FILE,
};
use semboost_diffusion::data::{MotionData, MotionSource};
use semboost_diffusion::LoadedModel;
use semboost_diffusion::{Respacing, SamplerConfig, SamplerKind, Trainer};
use semboost_model::text::{ClipTextConfig, TextEncoder};

/// Width of the tiny tower (sentence and word embeddings alike).
const WIDTH: usize = 16;
/// CLIP's BPE vocabulary and context length (the tokenizer is the real one).
const CLIP_VOCAB: usize = 49408;
const CLIP_CONTEXT: usize = 77;
const TRAIN_STEPS: usize = 4;

/// Deterministic pseudo-random values in `[-scale, scale]`.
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

/// A 2-layer, 16-wide CLIPTextModelWithProjection under Hugging Face names, plus config.json.
fn write_tiny_clip(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let (d, ff, layers) = (WIDTH, 2 * WIDTH, 2);
    let mut rng = Lcg(7);
    let mut tensors: Vec<(String, Vec<usize>, Vec<f32>)> = Vec::new();
    let mut put = |name: String, shape: Vec<usize>, scale: f32| {
        let n = shape.iter().product();
        tensors.push((name, shape, rng.values(n, scale)));
    };
    let config = ClipTextConfig::new()
        .with_vocab_size(CLIP_VOCAB)
        .with_hidden_size(d)
        .with_intermediate_size(ff)
        .with_num_hidden_layers(layers)
        .with_max_position_embeddings(CLIP_CONTEXT)
        .with_projection_dim(Some(d));
    for (name, shape) in config.hf_parameter_shapes() {
        let scale = tiny_scale(&name);
        put(name, shape, scale);
    }
    let bytes: HashMap<&str, Vec<u8>> = tensors
        .iter()
        .map(|(name, _, v)| {
            (
                name.as_str(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views: Vec<(&str, TensorView)> = tensors
        .iter()
        .map(|(name, shape, _)| {
            let view = TensorView::new(Dtype::F32, shape.clone(), &bytes[name.as_str()]).unwrap();
            (name.as_str(), view)
        })
        .collect();
    safetensors::serialize_to_file(views, None, &dir.join("model.safetensors")).unwrap();
    let json = format!(
        r#"{{"architectures": ["CLIPTextModelWithProjection"], "vocab_size": {CLIP_VOCAB}, "hidden_size": {d},
            "intermediate_size": {ff}, "num_hidden_layers": {layers}, "num_attention_heads": 2,
            "max_position_embeddings": {CLIP_CONTEXT}, "projection_dim": {d},
            "hidden_act": "quick_gelu", "layer_norm_eps": 1e-05}}"#
    );
    std::fs::write(dir.join("config.json"), json).unwrap();
}

/// A small procedural dataset (full mix, original captions only).
fn write_dataset(dir: &Path) {
    let config = semboost_synth::SynthConfig {
        clips: 12,
        seed: 5,
        threads: 2,
    };
    semboost_synth::write_dataset(dir, &config, &|_| {}, &AtomicBool::new(false)).unwrap();
}

/// A tiny CAMD conditioned by the frozen CLIP at `weights`.
fn config_text(data: &Path, text: &str) -> String {
    format!(
        r#"
{TINY_CAMD_MODEL}
[text]
{text}

[diffusion]
schedule = "cosine"
steps = 50

[data]
dir = {data:?}
features = 263
max_motion_length = 40

[train]
batch_size = 4
max_steps = {TRAIN_STEPS}
seed = 0
cond_drop_prob = 0.1
lr = {{ lr = 1e-3, warmup_steps = 1, cycle_steps = 10 }}
optimizer = {{ grad_clip_norm = 1.0 }}
ema = {{ decay = 0.9, warmup = true }}

[run]
out_dir = "run"
checkpoint_every = 100
"#
    )
}

fn clip_table(weights: &Path, d_model: usize) -> String {
    format!("kind = \"clip\"\nweights = {weights:?}\nd_model = {d_model}")
}

fn parse(text: &str, dir: &Path) -> semboost_diffusion::Result<ExperimentConfig> {
    ExperimentConfig::from_toml_str(text, &dir.join("test.toml"))
}

struct Fixture {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    clip: PathBuf,
    data: PathBuf,
}

fn fixture() -> Fixture {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().to_path_buf();
    let clip = root.join("clip");
    let data = root.join("data");
    write_tiny_clip(&clip);
    write_dataset(&data);
    Fixture {
        _tmp: tmp,
        root,
        clip,
        data,
    }
}

#[test]
fn frozen_clip_trains_saves_and_generates() {
    let f = fixture();
    let config = parse(&config_text(&f.data, &clip_table(&f.clip, WIDTH)), &f.root).unwrap();
    let encoder = load_frozen_encoder(&config.text, &f.root, &Device::default())
        .unwrap()
        .expect("kind = clip loads an encoder");
    assert_eq!(encoder.name(), "clip");
    assert_eq!(encoder.max_tokens(), CLIP_CONTEXT);

    // The trained module is the denoiser alone: nothing of CLIP reaches the optimiser.
    let device = Device::default().autodiff();
    let model = TextDenoiser::init(&config, 0, &device).unwrap();
    assert!(!model.has_learned_encoder());
    assert_eq!(model.num_params(), model.denoiser.num_params());

    let data = MotionData::load(&f.data, &config.data).unwrap();
    let stats = data.stats.clone();
    let distinct = {
        let set: std::collections::BTreeSet<&str> = data.captions().into_iter().collect();
        set.len()
    };
    let conditioner = TextConditioner::Frozen(FrozenConditioner {
        encoder: encoder.clone(),
    });
    let mut source = MotionSource::new(data, conditioner, &config.data);
    let schedule = config.diffusion.build().unwrap();
    let samples = source.data().samples.len();
    let mut trainer = Trainer::new(model, schedule, config.train.clone(), samples, device).unwrap();
    for _ in 0..TRAIN_STEPS {
        let stats = trainer.step(&mut source).unwrap();
        assert!(stats.loss.is_finite() && stats.grad_norm.is_finite());
    }
    // Each caption is encoded once: the cache holds at most the distinct captions drawn.
    let cached = encoder.len();
    assert!(cached >= 1 && cached <= distinct, "{cached} of {distinct}");

    let ckpt = f.root.join("ckpt");
    let meta = CheckpointMeta::new(trainer.steps_done(), trainer.state().last_loss, None);
    save_checkpoint(&ckpt, &trainer, &config, None, &stats, &meta).unwrap();
    assert!(
        !ckpt.join(TOKENIZER_FILE).exists(),
        "a frozen run has no tokenizer"
    );
    let saved = std::fs::read_to_string(ckpt.join(CONFIG_FILE)).unwrap();
    assert!(saved.contains("kind = \"clip\""), "{saved}");
    assert!(saved.contains(f.clip.to_str().unwrap()), "{saved}");

    let loaded = LoadedModel::load(&ckpt, &Device::default()).unwrap();
    assert!(loaded.text_encoder.is_some());
    let sampler = SamplerConfig {
        kind: SamplerKind::Ddim,
        respacing: Respacing::Steps(5),
        guidance_scale: Some(2.5),
        ..SamplerConfig::default()
    };
    let motions = loaded
        .generate(&["a person walks forward"], 24, &sampler, &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(motions.len(), 1);
    assert_eq!(motions[0].joints.len(), 24);
    // Same caption → the same embedding as training saw (frozen weights, cached or not).
    let a = loaded.encode_texts(&["a person jumps"]).unwrap();
    let b = semboost_diffusion::checkpoint::encode_frozen(
        &encoder,
        &["a person jumps"],
        &Device::default(),
    )
    .unwrap();
    let values = |t: burn::tensor::Tensor<2>| t.into_data().try_into_vec::<f32>().unwrap();
    assert_eq!(values(a.sentence.clone()), values(b.sentence));

    // The saved denoiser is the trainer's EMA, value for value: the same forward on the same
    // input gives the same numbers (f32 weights written and read back exactly).
    let ema = trainer
        .ema()
        .expect("the config keeps an EMA")
        .model()
        .denoiser
        .clone()
        .valid();
    let dim = semboost_model::Denoiser::feature_dim(&ema);
    let inference = Device::default();
    let x = burn::tensor::Tensor::<3>::random(
        [1, 24, dim],
        burn::tensor::Distribution::Default,
        &inference,
    );
    let t = burn::tensor::Tensor::<1, burn::tensor::Int>::from_data([500i64], &inference);
    let keep = burn::tensor::Tensor::<1, burn::tensor::Bool>::from_data([false], &inference);
    let forward = |m: &semboost_model::AnyDenoiser| {
        semboost_model::Denoiser::denoise(m, x.clone(), t.clone(), &a, keep.clone(), None)
            .into_data()
            .try_into_vec::<f32>()
            .unwrap()
    };
    assert_eq!(forward(&loaded.model.denoiser), forward(&ema));

    // The weights are recorded, not copied: without them the checkpoint does not load.
    std::fs::rename(&f.clip, f.root.join("moved")).unwrap();
    let err = LoadedModel::load(&ckpt, &Device::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(f.clip.to_str().unwrap()) && err.contains("missing"),
        "{err}"
    );
}

#[test]
fn frozen_kinds_check_their_keys() {
    let f = fixture();
    let no_weights = parse(
        &config_text(&f.data, "kind = \"clip\"\nd_model = 16"),
        &f.root,
    )
    .unwrap_err()
    .to_string();
    assert!(no_weights.contains("weights"), "{no_weights}");

    let learned_with_weights = parse(
        &config_text(
            &f.data,
            &format!("weights = {:?}\nd_model = 16\nd_ff = 32", f.clip),
        ),
        &f.root,
    )
    .unwrap_err()
    .to_string();
    assert!(
        learned_with_weights.contains("weights"),
        "{learned_with_weights}"
    );

    let wrong_width = parse(&config_text(&f.data, &clip_table(&f.clip, 64)), &f.root).unwrap();
    let err = load_frozen_encoder(&wrong_width.text, &f.root, &Device::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("d_model = 64") && err.contains("16"), "{err}");

    let absent = parse(
        &config_text(&f.data, &clip_table(&f.root.join("nowhere"), WIDTH)),
        &f.root,
    )
    .unwrap();
    let err = load_frozen_encoder(&absent.text, &f.root, &Device::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("nowhere") && err.contains("missing"), "{err}");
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
