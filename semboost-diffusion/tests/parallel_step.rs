//! The batch-parallel training step (`semboost_diffusion::train::parallel`, issue #21): a step
//! split into one autodiff graph per worker thread gives the loss and the updated weights of
//! the unsplit step.

mod common;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Bool, Device, Tensor, TensorData};
use common::TINY_CAMD_MODEL;
use semboost_diffusion::checkpoint::{ExperimentConfig, TextDenoiser, TokenCondition};
use semboost_diffusion::train::parallel::loss_and_gradients;
use semboost_diffusion::train::train_step;
use semboost_diffusion::{DiffusionBatch, SeededRng};
use semboost_model::text::TokenBatch;

const CLIPS: usize = 6;
const FRAMES: usize = 40;
const FEATURES: usize = 263;
const TOKENS: usize = 12;
const VOCAB: usize = 40;
const STEPS: u64 = 3;
/// Float reordering only: the chunks sum the same per-clip losses and gradients in another order.
const RTOL: f32 = 1e-5;
/// Of the learning rate × steps: AdamW divides each gradient component by its own running RMS,
/// so components whose gradients are near rounding level move by a rounding-driven share of the
/// learning rate either way (measured: 0.24 % of lr × steps on a 2-core AMD EPYC, 1.07 % on an
/// AVX-512 box, whose GEMM kernels round differently); a missing or doubled chunk
/// moves most components by a whole share.
const WEIGHT_ATOL_OF_STEPS: f32 = 3e-2;
const LR: f32 = 1e-2;

/// The run's tables below the tiny CAMD's `[model]` ([`TINY_CAMD_MODEL`]).
const CONFIG: &str = r#"
[text]
d_model = 32
n_heads = 2
n_layers = 1
d_ff = 64
max_tokens = 12

[diffusion]
schedule = "cosine"
steps = 100

[data]
dir = "unused"
features = 263
max_motion_length = 40

[train]
batch_size = 6
max_steps = 3
seed = 0
cond_drop_prob = 0.3
lambda_vel = 1.0
lr = { lr = 1e-2, warmup_steps = 1, cycle_steps = 10 }
optimizer = { grad_clip_norm = 1.0 }

[run]
out_dir = "run"
checkpoint_every = 100
"#;

/// Deterministic values in [-1, 1).
fn values(n: usize, seed: usize) -> Vec<f32> {
    (0..n)
        .map(|i| (((i * 7919 + seed * 104_729) % 2000) as f32) / 1000.0 - 1.0)
        .collect()
}

/// Clips of different lengths, with captions of different lengths.
fn batch(device: &Device) -> (DiffusionBatch, TokenCondition) {
    let lengths: Vec<usize> = (0..CLIPS).map(|c| FRAMES - 5 * c).collect();
    let mask: Vec<bool> = lengths
        .iter()
        .flat_map(|&len| (0..FRAMES).map(move |f| f < len))
        .collect();
    let motion = values(CLIPS * FRAMES * FEATURES, 1);
    let rows: Vec<Vec<u32>> = (0..CLIPS)
        .map(|c| {
            (0..3 + c)
                .map(|k| (2 + (c * 5 + k * 3) % (VOCAB - 2)) as u32)
                .collect()
        })
        .collect();
    let tokens = TokenBatch::from_rows(rows, TOKENS, 0, 0);
    let batch = DiffusionBatch {
        motion: Tensor::from_data(TensorData::new(motion, [CLIPS, FRAMES, FEATURES]), device),
        frame_mask: Tensor::<2, Bool>::from_data(TensorData::new(mask, [CLIPS, FRAMES]), device),
    };
    (batch, TokenCondition(tokens))
}

/// Every float parameter's values, in module order.
struct Weights(Vec<Vec<f32>>);

impl ModuleVisitor for Weights {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0
            .push(param.val().into_data().try_to_vec::<f32>().unwrap());
    }
}

/// Every float parameter's gradient, in module order.
struct Grads<'a>(&'a GradientsParams, Vec<Vec<f32>>);

impl ModuleVisitor for Grads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let grad = self
            .0
            .get::<D>(param.id)
            .expect("every parameter has a gradient");
        self.1.push(grad.into_data().try_to_vec::<f32>().unwrap());
    }
}

fn in_pool<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(work)
}

/// The first step's loss and gradients, on a pool of `threads` workers.
fn gradients(
    model: &TextDenoiser,
    config: &ExperimentConfig,
    threads: usize,
) -> (f32, Vec<Vec<f32>>) {
    in_pool(threads, || {
        let (batch, tokens) = batch(&model.devices()[0]);
        let schedule = config.diffusion.build().unwrap();
        let mut rng = SeededRng::new(7);
        let out =
            loss_and_gradients(model, &schedule, &config.train, &batch, &tokens, &mut rng).unwrap();
        let mut grads = Grads(&out.grads, Vec::new());
        model.visit(&mut grads);
        (out.loss, grads.1)
    })
}

/// The losses of `STEPS` steps from `model` and the weights after them, on a rayon pool of
/// `threads` workers (the batch-parallel step makes one chunk per worker).
fn train(model: &TextDenoiser, config: &ExperimentConfig, threads: usize) -> (Vec<f32>, Weights) {
    in_pool(threads, || {
        let device = model.devices()[0].clone();
        let (batch, tokens) = batch(&device);
        let schedule = config.diffusion.build().unwrap();
        let mut optimizer = config.train.optimizer.init();
        let mut rng = SeededRng::new(7);
        let mut model = model.clone();
        let mut losses = Vec::new();
        for step in 0..STEPS {
            let (next, stats) = train_step(
                &model,
                &mut optimizer,
                &schedule,
                &config.train,
                &batch,
                &tokens,
                &mut rng,
                step,
            )
            .unwrap();
            losses.push(stats.loss);
            model = next;
        }
        let mut weights = Weights(Vec::new());
        model.visit(&mut weights);
        (losses, weights)
    })
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= RTOL * a.abs().max(b.abs()).max(1e-3)
}

/// Largest difference of two parameter lists, and the largest magnitude of the first.
fn worst(a: &[f32], b: &[f32]) -> (f32, f32) {
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    (diff, a.iter().map(|x| x.abs()).fold(0.0, f32::max))
}

fn tiny_model() -> (TextDenoiser, ExperimentConfig) {
    let text = format!("{TINY_CAMD_MODEL}{CONFIG}");
    let config = ExperimentConfig::from_toml_str(&text, std::path::Path::new("test.toml")).unwrap();
    assert_eq!(config.train.lr.lr as f32, LR);
    let device = semboost_model::test_device().autodiff();
    (TextDenoiser::init(&config, VOCAB, &device).unwrap(), config)
}

#[test]
fn chunked_gradients_are_the_whole_batchs() {
    let (model, config) = tiny_model();
    let (loss, grads) = gradients(&model, &config, 1);
    for threads in [2, 4] {
        let (chunked_loss, chunked) = gradients(&model, &config, threads);
        assert!(
            close(loss, chunked_loss),
            "{threads} threads: loss {chunked_loss} vs {loss}"
        );
        assert_eq!(chunked.len(), grads.len());
        for (p, (a, b)) in grads.iter().zip(&chunked).enumerate() {
            let (diff, scale) = worst(a, b);
            assert!(
                diff <= RTOL * scale.max(1e-6),
                "{threads} threads, parameter {p}: gradient differs by {diff} (largest {scale})"
            );
        }
    }
    assert!(grads.iter().flatten().any(|g| *g != 0.0));
}

#[test]
fn a_step_split_over_threads_gives_the_unsplit_steps_losses_and_weights() {
    let (model, config) = tiny_model();
    let (one_losses, one_weights) = train(&model, &config, 1);
    for threads in [2, 4] {
        let (losses, weights) = train(&model, &config, threads);
        for (step, (a, b)) in one_losses.iter().zip(&losses).enumerate() {
            assert!(
                close(*a, *b),
                "{threads} threads, step {step}: loss {b} vs {a}"
            );
        }
        assert_eq!(weights.0.len(), one_weights.0.len());
        let atol = WEIGHT_ATOL_OF_STEPS * LR * STEPS as f32;
        for (p, (a, b)) in one_weights.0.iter().zip(&weights.0).enumerate() {
            let (diff, _) = worst(a, b);
            assert!(
                diff <= atol,
                "{threads} threads, parameter {p}: differs by {diff}"
            );
        }
    }
    // The steps did train: the weights moved.
    let mut initial = Weights(Vec::new());
    model.visit(&mut initial);
    assert!(initial.0 != one_weights.0);
}

#[test]
fn a_condition_with_too_few_captions_is_an_error_on_any_thread_count() {
    let (model, config) = tiny_model();
    for threads in [1, 2] {
        let message = in_pool(threads, || {
            let (batch, tokens) = batch(&model.devices()[0]);
            let short = TokenCondition(tokens.0.rows(0..CLIPS - 2));
            let schedule = config.diffusion.build().unwrap();
            let mut rng = SeededRng::new(7);
            match loss_and_gradients(&model, &schedule, &config.train, &batch, &short, &mut rng) {
                Ok(_) => panic!(
                    "{threads} threads: {} captions for {CLIPS} clips trained",
                    CLIPS - 2
                ),
                Err(e) => e.to_string(),
            }
        });
        assert!(
            message.contains("text.sentence"),
            "{threads} threads: {message}"
        );
    }
}
