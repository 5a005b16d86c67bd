//! Training throughput and generation latency of the real model path (TextDenoiser = CAMD +
//! learned text encoder):
//!
//! - `training/step_smoke`: one optimiser step at `configs/smoke.toml` size;
//! - `training/step_paper_b{2,8}`: one optimiser step at `configs/camd_enhanced.toml` width
//!   (196 × 269, D = 512, 8 layers) with batch 2 and 8 instead of the paper's 64 — a batch-64
//!   step takes about a minute on two CPU cores, too slow for criterion's ten samples. Step time
//!   is close to linear in the batch here, so models/TRAINING.md extrapolates batch 64 from the
//!   two (t(64) ≈ t(8) + 56 · (t(8) − t(2)) / 6);
//! - `generate/demo_steps_{1000,50,20,10}`: one sentence with the shipped demo model, guided
//!   DDIM (1000 = the full schedule).
//!
//! it/s = 1 / (time per step). Data comes from an in-memory stand-in source with the configs'
//! shapes, so the numbers are the model's, not the disk's.

use std::ops::ControlFlow;
use std::path::Path;

use burn::tensor::{Bool, Device, Tensor, TensorData};
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use semboost_diffusion::checkpoint::{ExperimentConfig, TextDenoiser, TokenCondition};
use semboost_diffusion::LoadedModel;
use semboost_diffusion::{
    BatchSource, DiffusionBatch, Respacing, SamplerConfig, SamplerKind, SeededRng, Trainer,
};
use semboost_model::text::TokenBatch;

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
/// Stand-in vocabulary of the benches (the tokenizer is not timed).
const VOCAB: usize = 500;
/// Stand-in caption length in tokens.
const CAPTION_TOKENS: usize = 20;

/// Random normalised motions and token ids of the config's shapes.
struct StandInData {
    frames: usize,
    features: usize,
    max_tokens: usize,
    clips: usize,
}

impl BatchSource<TextDenoiser> for StandInData {
    type Condition = TokenCondition;

    fn len(&self) -> usize {
        self.clips
    }

    fn batch(
        &mut self,
        indices: &[usize],
        rng: &mut SeededRng,
        device: &Device,
    ) -> semboost_diffusion::Result<(DiffusionBatch, TokenCondition)> {
        let b = indices.len();
        let motion = rng.normal([b, self.frames, self.features], device);
        let mask = Tensor::<2, Bool>::from_data(
            TensorData::new(vec![true; b * self.frames], [b, self.frames]),
            device,
        );
        let rows = indices
            .iter()
            .map(|i| {
                (0..CAPTION_TOKENS)
                    .map(|k| ((i * 31 + k * 7) % (VOCAB - 2) + 2) as u32)
                    .collect()
            })
            .collect();
        let tokens = TokenBatch::from_rows(rows, self.max_tokens, 0, 0);
        Ok((
            DiffusionBatch {
                motion,
                frame_mask: mask,
            },
            TokenCondition(tokens),
        ))
    }
}

/// A trainer for `config_name`, with its batch size replaced by `batch` when given.
fn trainer(config_name: &str, batch: Option<usize>) -> (Trainer<TextDenoiser>, StandInData) {
    let mut config =
        ExperimentConfig::from_file(&Path::new(CONFIGS).join(config_name)).expect("config");
    if let Some(b) = batch {
        config.train.batch_size = b;
    }
    let device = Device::default().autodiff();
    let model = TextDenoiser::init(&config, VOCAB, &device).expect("model");
    let schedule = config.diffusion.build().expect("schedule");
    let clips = config.train.batch_size * 4;
    let data = StandInData {
        frames: config.data.max_motion_length,
        features: config.data.features,
        max_tokens: config.text.max_tokens,
        clips,
    };
    let trainer =
        Trainer::new(model, schedule, config.train.clone(), clips, device).expect("trainer");
    (trainer, data)
}

fn bench_training(c: &mut Criterion) {
    let mut group = c.benchmark_group("training");
    group.sample_size(10);
    // A paper-size step takes seconds on a CPU: one step per sample instead of criterion's
    // linearly growing iteration counts keeps the run to about ten steps.
    group.sampling_mode(SamplingMode::Flat);
    for (name, config, batch) in [
        ("step_smoke", "smoke.toml", None),
        ("step_paper_b2", "camd_enhanced.toml", Some(2)),
        ("step_paper_b8", "camd_enhanced.toml", Some(8)),
    ] {
        let (mut trainer, mut data) = trainer(config, batch);
        group.bench_function(name, |b| b.iter(|| trainer.step(&mut data).expect("step")));
    }
    group.finish();
}

fn bench_generate(c: &mut Criterion) {
    let Ok(model) = LoadedModel::load(Path::new(DEMO), &Device::default()) else {
        eprintln!("generate benches skipped: no demo model at {DEMO}");
        return;
    };
    let mut group = c.benchmark_group("generate");
    group.sample_size(10);
    for steps in [1000, 50, 20, 10] {
        let sampler = SamplerConfig {
            kind: SamplerKind::Ddim,
            respacing: if steps == model.config.diffusion.steps {
                Respacing::Full
            } else {
                Respacing::Steps(steps)
            },
            guidance_scale: Some(2.5),
            ..SamplerConfig::default()
        };
        let frames = model.max_frames();
        group.bench_function(format!("demo_steps_{steps}"), |b| {
            b.iter(|| {
                model
                    .generate(
                        &["a person walks forward and waves"],
                        frames,
                        &sampler,
                        &mut |_| ControlFlow::Continue(()),
                    )
                    .expect("generate")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_training, bench_generate);
criterion_main!(benches);
