//! The headline timings of `semboost bench` (issue #9) in under a minute — denoiser forwards at
//! the paper's size, one guided sampler step, whole 20- and 50-step generations, the shipped
//! model's 6 s generation (`shipped_generate_6s_50`, issue #22) and the same on a trajectory
//! (`shipped_controlled_6s_50`, issue #40), a 3-caption DoubleTake long
//! motion (`long_3x196_20`, issue #19), a training step at the paper's size and one of the
//! shipped model's configuration (`train_step_demo`, batch 16, issue #21) and the backend's
//! matmul rate — as a [`BenchReport`] (`{"backend", "threads", "results": [{"name", "ms",
//! "gflops"}]}`, `ms` = median).
//!
//! Sizes: D = 512, 8 layers, 4 heads, ff 1024, batch 2 (one classifier-free-guidance pair),
//! 196 frames, 77 word tokens, 512-wide text embeddings. FLOPs are the analytic counts of
//! `semboost_model::params` (2 × multiply-adds of every matmul/conv), so GFLOP/s compares
//! directly with `benches/reference/denoisers_torch.py`, which times the same networks in
//! PyTorch. `camd_forward` is one guidance pair (what a guided step runs: one `x_t`, the
//! condition kept and dropped), `camd_forward_unrelated` two clips with nothing in common; the
//! GFLOP/s of both count the full network, work skipped or shared included.

use std::ops::ControlFlow;
use std::time::Instant;

use burn::tensor::{Bool, Device, Distribution, Int, Tensor, TensorData};
use semboost_diffusion::checkpoint::{TextDenoiser, TokenCondition};
use semboost_diffusion::long_motion::double_take_sample;
use semboost_diffusion::train::train_step;
use semboost_diffusion::{
    BetaSchedule, ConditionSource, DiffusionBatch, DoubleTake, GuidedDenoiser, LongPlan,
    LrScheduleConfig, NoiseSchedule, OptimizerConfig, Respacing, Sampler, SamplerConfig,
    SamplerKind, SeededRng, TrainConfig,
};
use semboost_model::params::{forward_flops, matmul_flops, train_step_flops};
use semboost_model::{AnyDenoiser, Arch, Denoiser, DenoiserConfig, DenoiserSpec, TextCondition};
use serde::Serialize;

use crate::error::{BenchError, Context, Result};

/// Clips per forward: one conditional and one unconditional sample (a CFG pair).
const BATCH: usize = 2;
/// Frames per clip (HumanML3D's 196-frame window, CAMD's internal length).
const FRAMES: usize = 196;
/// Word tokens of the text condition (CLIP's context).
const WORDS: usize = 77;
/// Width of the sentence and word embeddings (CLIP ViT-B/32).
const TEXT_DIM: usize = 512;
/// Training steps of the noise schedule the sampler benches respace.
const SCHEDULE_STEPS: usize = 1000;
/// Guidance scale of the sampler benches (SemanticBoost's default).
const GUIDANCE: f32 = 2.5;
/// Captions of the long-motion timing (the three-part story).
const LONG_SEGMENTS: usize = 3;
/// Name of the long-motion timing: 3 segments of 196 frames, 20 steps.
const LONG_NAME: &str = "long_3x196_20";
/// Name of the shipped-model timing: what `semboost generate --text …` does after loading.
const SHIPPED_NAME: &str = "shipped_generate_6s_50";
/// The same generation on a dense trajectory (issue #40: the cost of spatial control).
const SHIPPED_CONTROLLED_NAME: &str = "shipped_controlled_6s_50";
/// Length of the shipped-model timing (issue #22: a 6 s motion in at most 1 s on 2 cores).
const SHIPPED_SECONDS: f64 = 6.0;

/// Name of the shipped model's training-step timing (issue #21).
const DEMO_TRAIN_NAME: &str = "train_step_demo";
/// Clips per step of that timing.
const DEMO_TRAIN_BATCH: usize = 16;

/// Matmuls timed back to back per GEMM sample, so one read-back is amortised.
const GEMM_CALLS: usize = 20;

/// Which timings to run and how often.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Timed repetitions of each forward/step (the 50-step generation runs once).
    pub reps: usize,
    /// Run only the timings whose names start with one of these prefixes; all when empty.
    pub only: Vec<String>,
}

impl BenchOptions {
    /// Whether the timing called `name` was asked for.
    fn wants(&self, name: &str) -> bool {
        self.only.is_empty() || self.only.iter().any(|p| name.starts_with(p.as_str()))
    }
}

/// One timing.
#[derive(Debug, Serialize)]
pub struct BenchResult {
    pub name: String,
    /// Median wall time in milliseconds.
    pub ms: f64,
    /// Analytic FLOPs / median time, when the work has a FLOP count.
    pub gflops: Option<f64>,
}

/// The whole report.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    pub backend: String,
    pub threads: usize,
    /// 1-minute load average when the run started (other processes skew timings).
    pub load_average: Option<f64>,
    pub results: Vec<BenchResult>,
}

/// Runs the headline timings `options` asks for on `device` (`backend` and `threads` are
/// recorded in the report).
pub fn run_headline(
    options: &BenchOptions,
    device: &Device,
    backend: &str,
    threads: usize,
) -> Result<BenchReport> {
    if options.reps == 0 {
        return Err(BenchError::Options("--reps must be at least 1".into()));
    }
    let args = options;
    let device = device.clone();
    let load_average = load_average();
    let mut results = Vec::new();
    let camd = paper_config(Arch::Camd)?;
    let mdm = paper_config(Arch::Mdm)?;
    let camd_model = camd.init(&device)?;
    let mdm_model = mdm.init(&device)?;
    let text = text_condition(BATCH, &device);

    let flops = forward_flops(&camd, BATCH, FRAMES, WORDS);
    for (name, pair) in [
        ("camd_forward", ForwardPair::Guidance),
        ("camd_forward_unrelated", ForwardPair::Unrelated),
    ] {
        if args.wants(name) {
            let ms = time_forward(&camd_model, &text, pair, args.reps, &device);
            results.push(BenchResult::new(name, ms, Some(flops)));
        }
    }
    if args.wants("mdm_forward") {
        let mdm_flops = forward_flops(&mdm, BATCH, FRAMES, WORDS);
        let ms = time_forward(&mdm_model, &text, ForwardPair::Guidance, args.reps, &device);
        results.push(BenchResult::new("mdm_forward", ms, Some(mdm_flops)));
    }
    if args.wants("sampler_step_cfg") {
        results.push(time_sampler_step(&camd_model, args.reps, &device)?.with_flops(flops));
    }
    for (steps, reps) in [(20, args.reps.min(3)), (50, 1)] {
        let name = format!("generate_{steps}");
        if args.wants(&name) {
            let ms = time_generate(&camd_model, steps, reps, &device)?;
            results.push(BenchResult::new(&name, ms, Some(steps as f64 * flops)));
        }
    }
    for (name, controlled) in [(SHIPPED_NAME, false), (SHIPPED_CONTROLLED_NAME, true)] {
        if args.wants(name) {
            let ms = time_shipped_generate(args.reps.min(3), controlled, &device)?;
            results.push(BenchResult::new(name, ms, None));
        }
    }
    if args.wants(LONG_NAME) {
        let ms = time_long_motion(&camd_model, LONG_SEGMENTS, 20, args.reps.min(3), &device)?;
        results.push(BenchResult::new(LONG_NAME, ms, None));
    }
    if args.wants("train_step") {
        let ms = time_train_step(&camd, args.reps.min(3), &device)?;
        let train_flops = train_step_flops(&camd, BATCH, FRAMES, WORDS);
        results.push(BenchResult::new("train_step", ms, Some(train_flops)));
    }
    if args.wants(DEMO_TRAIN_NAME) {
        let ms = time_train_step_demo(args.reps.min(3), &device)?;
        results.push(BenchResult::new(DEMO_TRAIN_NAME, ms, None));
    }
    if args.wants("gemm") {
        results.extend(time_gemms(args.reps, &device));
    }

    Ok(BenchReport {
        backend: backend.to_string(),
        threads,
        load_average,
        results,
    })
}

impl BenchReport {
    /// The report as the table `semboost bench` prints.
    pub fn table(&self) -> String {
        let mut out = format!(
            "backend {}, {} threads, load average {}\n",
            self.backend,
            self.threads,
            self.load_average
                .map_or("unknown".to_string(), |l| format!("{l:.2}"))
        );
        out += &format!("{:<24} {:>12} {:>10}\n", "name", "ms", "GFLOP/s");
        for r in &self.results {
            let gflops = r.gflops.map_or("-".to_string(), |g| format!("{g:.1}"));
            out += &format!("{:<24} {:>12.2} {:>10}\n", r.name, r.ms, gflops);
        }
        out
    }
}

impl BenchResult {
    fn new(name: &str, ms: f64, flops: Option<f64>) -> Self {
        Self {
            name: name.to_string(),
            ms,
            gflops: flops.map(|f| f / (ms * 1e-3) / 1e9),
        }
    }

    fn with_flops(self, flops: f64) -> Self {
        Self::new(&self.name, self.ms, Some(flops))
    }
}

pub fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

fn paper_config(arch: Arch) -> Result<DenoiserConfig> {
    DenoiserSpec::preset(arch)
        .resolve()
        .with_context(|| format!("paper-size {arch:?} preset"))
}

/// Random stand-in for CLIP's sentence and 77 word embeddings, batch `b`.
fn text_condition(b: usize, device: &Device) -> TextCondition {
    let normal = Distribution::Normal(0.0, 1.0);
    TextCondition {
        sentence: Tensor::random([b, TEXT_DIM], normal, device),
        words: Tensor::random([b, WORDS, TEXT_DIM], normal, device),
        word_mask: Tensor::from_data(TensorData::new(vec![true; b * WORDS], [b, WORDS]), device),
    }
}

/// Untimed calls before the timed ones. Three, not one: the first forwards after start-up
/// still grow the allocator's heaps (fresh pages to fault in and zero), which made a CAMD
/// forward's median of five read up to ≈ 25 % above the same forward inside the later
/// sampler-step timing. `benches/reference/denoisers_torch.py` warms up as often.
const WARM_UP_CALLS: usize = 3;

/// Median of `reps` timings of `work` (after [`WARM_UP_CALLS`] untimed calls), in milliseconds.
fn median_ms(reps: usize, mut work: impl FnMut()) -> f64 {
    for _ in 0..WARM_UP_CALLS {
        work();
    }
    median_ms_cold(reps, work)
}

/// Median of `reps` timings of `work` without a warm-up call (for the long generations, which
/// run after the forwards have warmed the allocator and the thread pool).
fn median_ms_cold(reps: usize, mut work: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            work();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let mid = times.len() / 2;
    if times.len().is_multiple_of(2) {
        0.5 * (times[mid - 1] + times[mid])
    } else {
        times[mid]
    }
}

/// What the two clips of a timed forward are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ForwardPair {
    /// One guidance pair, as every guided sampler step runs it: the same `x_t` and step, the
    /// condition kept in the first clip and dropped in the second. CAMD's CPU path computes the
    /// text-independent frame tokens once for both and skips the second clip's cross-attention
    /// (its memory is one repeated row).
    Guidance,
    /// Two unrelated conditional clips (different `x_t` and steps): nothing to share, the
    /// network's raw cost.
    Unrelated,
}

/// One forward of two clips (see [`ForwardPair`]), read back to force execution.
fn time_forward(
    model: &AnyDenoiser,
    text: &TextCondition,
    pair: ForwardPair,
    reps: usize,
    device: &Device,
) -> f64 {
    let normal = Distribution::Normal(0.0, 1.0);
    let feats = model.feature_dim();
    let (x, steps, drops) = match pair {
        ForwardPair::Guidance => {
            let x: Tensor<3> = Tensor::random([1, FRAMES, feats], normal, device);
            (
                Tensor::cat(vec![x.clone(), x], 0),
                [500i64, 500],
                [false, true],
            )
        }
        ForwardPair::Unrelated => {
            let x = Tensor::random([BATCH, FRAMES, feats], normal, device);
            (x, [10, 700], [false, false])
        }
    };
    let t = Tensor::<1, Int>::from_data(TensorData::new(steps.to_vec(), [BATCH]), device);
    let drop = Tensor::<1, Bool>::from_data(TensorData::new(drops.to_vec(), [BATCH]), device);
    median_ms(reps, || {
        let out = model.denoise(x.clone(), t.clone(), text, drop.clone(), None);
        let _ = out.into_data();
    })
}

fn sampler(steps: usize, kind: SamplerKind) -> Result<Sampler> {
    let base = NoiseSchedule::new(BetaSchedule::Cosine, SCHEDULE_STEPS)?;
    let config = SamplerConfig {
        kind,
        respacing: Respacing::Steps(steps),
        guidance_scale: Some(GUIDANCE),
        ..SamplerConfig::default()
    };
    Ok(Sampler::new(&base, config)?)
}

/// One guided DDPM step of one 196-frame sentence (one forward of the doubled batch).
fn time_sampler_step(model: &AnyDenoiser, reps: usize, device: &Device) -> Result<BenchResult> {
    let sampler = sampler(50, SamplerKind::Ddpm)?;
    let text = text_condition(1, device);
    let guided = GuidedDenoiser::new(model, &text, Some(GUIDANCE), None)?;
    let mut rng = SeededRng::new(1);
    let x = rng.normal([1, FRAMES, model.feature_dim()], device);
    let ms = median_ms(reps, || {
        let _ = sampler.step(&guided, x.clone(), 25, &mut rng).into_data();
    });
    Ok(BenchResult::new("sampler_step_cfg", ms, None))
}

/// A whole guided DDIM generation of one 196-frame sentence (the CLI's default sampler).
fn time_generate(model: &AnyDenoiser, steps: usize, reps: usize, device: &Device) -> Result<f64> {
    let sampler = sampler(steps, SamplerKind::Ddim)?;
    let text = text_condition(1, device);
    let mut failure = None;
    let ms = median_ms_cold(reps, || {
        match sampler.sample(model, &text, FRAMES, None, &mut |_| {
            ControlFlow::Continue(())
        }) {
            Ok(x) => {
                let _ = x.into_data();
            }
            Err(e) => failure = Some(e),
        }
    });
    match failure {
        Some(e) => Err(e).context("sampling"),
        None => Ok(ms),
    }
}

/// The shipped model (embedded checkpoint) generating one 6 s motion the way `semboost generate`
/// does by default: text encoding, 50 guided DDIM steps, joint recovery and the foot-contact
/// cleanup (loading the checkpoint is not timed). `controlled`: on a dense 6 s quarter-circle
/// of pelvis targets (`generate --trajectory`: the root path, foot lock and joint projections
/// at every step).
fn time_shipped_generate(reps: usize, controlled: bool, device: &Device) -> Result<f64> {
    let dir = semboost_diffusion::pipeline::checkpoint_or_default(None)?;
    let model = semboost_diffusion::LoadedModel::load(&dir, device)?;
    let frames = semboost_diffusion::pipeline::frames_for_seconds(SHIPPED_SECONDS)?;
    let sampler = SamplerConfig {
        kind: SamplerKind::Ddim,
        respacing: Respacing::for_steps(50, model.config.diffusion.steps),
        guidance_scale: Some(GUIDANCE),
        ..SamplerConfig::default()
    };
    let path: Vec<Option<[f32; 2]>> = (0..frames)
        .map(|t| {
            let a = std::f32::consts::FRAC_PI_2 * t as f32 / frames as f32;
            Some([4.0 * (1.0 - a.cos()), 4.0 * a.sin()])
        })
        .collect();
    let targets = semboost_motion::control::ControlTargets::trajectory(&path);
    let mut failure = None;
    let text = "a person walks forward";
    let ms = median_ms_cold(reps, || {
        let mut quiet = |_| ControlFlow::Continue(());
        // Both include the cleanup, as `semboost generate` writes it.
        let outcome = if controlled {
            model
                .generate_controlled(text, &targets, &sampler, &mut quiet)
                .map(|_| ())
        } else {
            model
                .generate(&[text], frames, &sampler, &mut quiet)
                .map(|_| ())
        };
        if let Err(e) = outcome {
            failure = Some(e);
        }
    });
    match failure {
        Some(e) => Err(e).context("shipped-model generation"),
        None => Ok(ms),
    }
}

/// A DoubleTake long motion of [`LONG_SEGMENTS`] 196-frame captions, 20 guided DDIM steps per
/// take (issue #19: at most 3.5 × `generate_20`, one segment of the same length and steps).
fn time_long_motion(
    model: &AnyDenoiser,
    segments: usize,
    steps: usize,
    reps: usize,
    device: &Device,
) -> Result<f64> {
    let sampler = sampler(steps, SamplerKind::Ddim)?;
    let text = text_condition(segments, device);
    let plan = LongPlan::new(&vec![FRAMES; segments], DoubleTake::default(), FRAMES)?;
    let mut failure = None;
    let ms = median_ms_cold(reps, || {
        if let Err(e) = double_take_sample(model, &sampler, &text, &plan, &mut |_| {
            ControlFlow::Continue(())
        }) {
            failure = Some(e);
        }
    });
    match failure {
        Some(e) => Err(e).context("long motion"),
        None => Ok(ms),
    }
}

/// One training step of CAMD at the paper's size on a batch of 2 clips with CLIP-sized text
/// embeddings: `semboost_diffusion::train::train_step` (noise, forward, x0 loss, backward,
/// AdamW; batch-parallel on CPU) as `semboost train` runs it.
fn time_train_step(config: &DenoiserConfig, reps: usize, device: &Device) -> Result<f64> {
    let device = device.clone().autodiff();
    let model = config.init(&device)?;
    let batch = random_batch(BATCH, FRAMES, model.feature_dim(), &device);
    let text = text_condition(BATCH, &device);
    let train = TrainConfig {
        lr: LrScheduleConfig {
            lr: 1e-4,
            min_lr: 1e-4,
            warmup_steps: 0,
            cycle_steps: 1,
        },
        optimizer: OptimizerConfig::default(),
        cond_drop_prob: 0.5,
        ema: None,
        batch_size: BATCH,
        max_steps: 1,
        seed: 0,
        lambda_vel: 0.0,
        devices: Vec::new(),
    };
    median_train_ms(model, &train, &batch, &text, reps)
}

/// One training step of the shipped model's configuration (`models/demo/config.toml`: its
/// `[model]`, learned `[text]` encoder and `[train]` objective) on a batch of
/// [`DEMO_TRAIN_BATCH`] 6 s clips, from random weights (the step's time does not depend on them).
fn time_train_step_demo(reps: usize, device: &Device) -> Result<f64> {
    let dir = semboost_diffusion::pipeline::checkpoint_or_default(None)?;
    let shipped = semboost_diffusion::LoadedModel::load(&dir, device)?;
    let device = device.clone().autodiff();
    let config = &shipped.config;
    let model = TextDenoiser::init(config, shipped.tokenizer.vocab_size(), &device)?;
    let captions = vec!["a person walks forward, then turns left and waves"; DEMO_TRAIN_BATCH];
    let tokens = shipped
        .tokenizer
        .tokenize(&captions, config.text.max_tokens)?;
    let frames = config.data.max_motion_length;
    let batch = random_batch(DEMO_TRAIN_BATCH, frames, model.feature_dim(), &device);
    let train = TrainConfig {
        batch_size: DEMO_TRAIN_BATCH,
        ..config.train.clone()
    };
    median_train_ms(model, &train, &batch, &TokenCondition(tokens), reps)
}

/// Clean motions x0 of standard-normal features, every frame valid.
fn random_batch(clips: usize, frames: usize, features: usize, device: &Device) -> DiffusionBatch {
    let normal = Distribution::Normal(0.0, 1.0);
    DiffusionBatch {
        motion: Tensor::random([clips, frames, features], normal, device),
        frame_mask: Tensor::from_data(
            TensorData::new(vec![true; clips * frames], [clips, frames]),
            device,
        ),
    }
}

/// Median time of [`train_step`]s from `model`, each step starting from the last one's weights.
fn median_train_ms<M, C>(
    model: M,
    config: &TrainConfig,
    batch: &DiffusionBatch,
    condition: &C,
    reps: usize,
) -> Result<f64>
where
    M: burn::module::Module + Denoiser + Sync,
    C: ConditionSource<M> + Sync,
{
    let schedule = NoiseSchedule::new(BetaSchedule::Cosine, SCHEDULE_STEPS)?;
    let mut optimizer = config.optimizer.init();
    let mut rng = SeededRng::new(0);
    let mut model = Some(model);
    let mut failure = None;
    let mut step = 0;
    let ms = median_ms(reps, || {
        let m = model.take().expect("model is put back after every step");
        match train_step(
            &m,
            &mut optimizer,
            &schedule,
            config,
            batch,
            condition,
            &mut rng,
            step,
        ) {
            Ok((next, _)) => model = Some(next),
            Err(e) => {
                failure.get_or_insert(e);
                model = Some(m);
            }
        }
        step += 1;
        // Wait for the update on asynchronous backends.
        let _ = batch.motion.device().sync();
    });
    match failure {
        Some(e) => Err(e).context("training step"),
        None => Ok(ms),
    }
}

/// Matmul rate at the model's shapes (`2·197` rows × 512 by 512, 768 and 1536 columns) and at
/// 1024³; `gemm` is the best of them.
fn time_gemms(reps: usize, device: &Device) -> Vec<BenchResult> {
    let rows = BATCH * (FRAMES + 1);
    let shapes = [
        (rows, 512, 512),
        (rows, 512, 768),
        (rows, 512, 1536),
        (1024, 1024, 1024),
    ];
    let mut out: Vec<BenchResult> = shapes
        .iter()
        .map(|&(m, k, n)| {
            let normal = Distribution::Normal(0.0, 1.0);
            let a: Tensor<2> = Tensor::random([m, k], normal, device);
            let b: Tensor<2> = Tensor::random([k, n], normal, device);
            let ms = median_ms(reps, || {
                let mut acc = a.clone().matmul(b.clone());
                for _ in 1..GEMM_CALLS {
                    acc = a.clone().matmul(b.clone());
                }
                let _ = acc.slice([0..1, 0..1]).into_data();
            }) / GEMM_CALLS as f64;
            BenchResult::new(
                &format!("gemm_{m}x{k}x{n}"),
                ms,
                Some(matmul_flops(m, k, n)),
            )
        })
        .collect();
    if let Some(best) = out
        .iter()
        .max_by(|a, b| a.gflops.unwrap_or(0.0).total_cmp(&b.gflops.unwrap_or(0.0)))
    {
        let gemm = BenchResult {
            name: "gemm".to_string(),
            ms: best.ms,
            gflops: best.gflops,
        };
        out.push(gemm);
    }
    out.push(time_linear_3d(reps, device));
    out
}

/// A `Linear`-shaped matmul as the layers issue it: `(2, 197, 512)` activations by a
/// `(512, 1536)` weight (burn folds or broadcasts the batch), to compare with the 2D rate.
fn time_linear_3d(reps: usize, device: &Device) -> BenchResult {
    let (k, n) = (512, 1536);
    let normal = Distribution::Normal(0.0, 1.0);
    let x: Tensor<3> = Tensor::random([BATCH, FRAMES + 1, k], normal, device);
    let w: Tensor<2> = Tensor::random([k, n], normal, device);
    let ms = median_ms(reps, || {
        let mut acc = burn::tensor::module::linear(x.clone(), w.clone(), None);
        for _ in 1..GEMM_CALLS {
            acc = burn::tensor::module::linear(x.clone(), w.clone(), None);
        }
        let _ = acc.slice([0..1, 0..1, 0..1]).into_data();
    }) / GEMM_CALLS as f64;
    let rows = BATCH * (FRAMES + 1);
    BenchResult::new(
        &format!("linear_{BATCH}x{}x{k}x{n}", FRAMES + 1),
        ms,
        Some(matmul_flops(rows, k, n)),
    )
}
