//! `semboost train --config FILE.toml [--resume | --init-from CHECKPOINT]`: trains a denoiser + learned text encoder on a
//! HumanML3D-layout dataset (or the embedded procedural one), with a progress bar, a JSONL log
//! of loss and learning rate, and periodic atomic checkpoints (keeping the last K and the best).
//! A NaN loss stops the run with the step number; the last good checkpoint stays. With `--nodes`
//! the process is one rank of a data-parallel group ([`super::data_parallel`]): rank 0 writes
//! the log and checkpoints, and `--resume` sends rank 0's newest checkpoint to every rank.

use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use burn::tensor::Device;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::retention::{self, BEST_DIR};
use semboost_diffusion::checkpoint::{
    load_frozen_encoder, read_meta, resolve_weights, save_checkpoint, CheckpointMeta,
    ExperimentConfig, FrozenConditioner, LearnedConditioner, LoadedModel, TextConditioner,
    TextDenoiser, TextSpec, TOKENIZER_FILE,
};
use semboost_diffusion::data::{DataConfig, MotionData, MotionSource, SynthSource};
use semboost_diffusion::{DiffusionError, StepStats, Trainer};
use semboost_model::text::{CaptionTokenizer, CaptionTokenizerConfig};

/// Name of the JSONL log inside the run directory.
pub const LOG_FILE: &str = "log.jsonl";

/// Train a text-to-motion diffusion model from a TOML config.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// The run's TOML config (see configs/).
    #[arg(long)]
    pub config: PathBuf,
    /// Continue from the newest checkpoint of the run directory (same config).
    #[arg(long)]
    pub resume: bool,
    /// Start a new run from this checkpoint's weights (its EMA when it kept one) and tokenizer,
    /// with a fresh optimiser, schedule and EMA: fine-tuning on new data. Its `[model]` and
    /// `[text]` tables must equal the config's.
    #[arg(long, value_name = "CHECKPOINT_DIR", conflicts_with = "resume")]
    pub init_from: Option<PathBuf>,
    /// Run directory, overriding `[run] out_dir`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar (the log and checkpoints are still written).
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub data_parallel: super::data_parallel::DataParallelArgs,
}

type Model = TextDenoiser;
type Source = MotionSource<TextConditioner>;

pub fn run(mut args: TrainArgs) -> anyhow::Result<()> {
    let mut config = ExperimentConfig::from_file(&args.config)?;
    let mut device_ranks =
        super::data_parallel::DeviceRanks::plan(&config.train.devices, &mut args.data_parallel)?;
    let plan = args.data_parallel.plan()?;
    if let Some(nodes) = args.data_parallel.nodes {
        if nodes as usize > config.train.batch_size {
            bail!(
                "--nodes {nodes}: [train] batch_size {} of {} leaves a rank without a clip; use at most {0} ranks",
                config.train.batch_size,
                args.config.display()
            );
        }
    }
    let base = args
        .config
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    // A frozen encoder's weights are recorded as an absolute path, so checkpoints find them
    // from anywhere.
    if let Some(weights) = resolve_weights(&config.text, &base) {
        config.text.weights = Some(
            std::path::absolute(&weights)
                .with_context(|| format!("[text] weights {}", weights.display()))?,
        );
    }
    // Frozen: not part of the trained module, embeddings cached per caption, no gradients.
    let frozen = load_frozen_encoder(&config.text, &base, &Device::default())?;
    let run_dir = args
        .out
        .clone()
        .unwrap_or_else(|| base.join(&config.run.out_dir));
    device_ranks.spawn(&args, &run_dir)?;
    let data_dir = prepare_data(&config.data, &base, &run_dir)?;
    let data = MotionData::load(&data_dir, &config.data)?;
    report_skipped(&data.skipped);
    let device = match device_ranks.own_device() {
        Some(kind) => semboost_model::device(kind)?,
        None => crate::backend::device()?,
    }
    .autodiff();
    let schedule = config.diffusion.build()?;
    let group = plan.map(|p| args.data_parallel.join(p)).transpose()?;
    let rank = group
        .as_ref()
        .map_or(0, |g| super::data_parallel::rank_of(g.as_ref()));
    let newest = match &group {
        Some(g) if args.resume => newest_in_group(g.as_ref(), &run_dir)?,
        _ => retention::newest_checkpoint(&run_dir)?,
    };
    let (mut trainer, tokenizer, past_seconds) = match (&newest, args.resume) {
        (Some((_, dir)), true) => resume(dir, &config, &data, schedule, device)?,
        (None, true) => bail!("--resume: {} has no checkpoint to resume from", run_dir.display()),
        (Some((step, dir)), false) => bail!(
            "{} already holds a checkpoint (step {step}, {}); pass --resume to continue it or --out for a new run",
            run_dir.display(),
            dir.display()
        ),
        (None, false) => match &args.init_from {
            Some(dir) => warm_start(dir, &config, &data, schedule, device)?,
            None => fresh(&config, &data, schedule, device)?,
        },
    };
    let conditioner = match (&frozen, &tokenizer) {
        (Some(encoder), _) => TextConditioner::Frozen(FrozenConditioner {
            encoder: encoder.clone(),
        }),
        (None, Some(tokenizer)) => TextConditioner::Learned(LearnedConditioner {
            tokenizer: tokenizer.clone(),
            max_tokens: config.text.max_tokens,
        }),
        (None, None) => bail!("internal: a learned text encoder needs its tokenizer"),
    };
    if let Some(g) = &group {
        super::data_parallel::join_trainer(&mut trainer, g)?;
    }
    let stats = data.stats.clone();
    let clips = data.samples.len();
    let mut source = MotionSource::new(data, conditioner, &config.data);
    let mut session = Session::new(
        &config,
        &run_dir,
        tokenizer,
        stats,
        past_seconds,
        args.quiet,
        &trainer,
        rank == 0,
    )?;
    if !args.quiet {
        let ranks = match &group {
            Some(_) => format!(
                " as rank {rank} of {}",
                args.data_parallel.nodes.unwrap_or(1)
            ),
            None => String::new(),
        };
        eprintln!(
            "training {} clips, {} steps of batch {}{ranks} → {}",
            clips,
            config.train.max_steps,
            config.train.batch_size,
            run_dir.display()
        );
    }
    session.train(trainer, &mut source)?;
    if let Some(g) = group {
        super::data_parallel::leave(g);
    }
    device_ranks.finish()
}

/// `--resume` in a data-parallel group: rank 0's newest checkpoint, sent to every rank (their
/// machines need not share its disk) and unpacked on the others into `SHARED_CHECKPOINT_DIR`.
fn newest_in_group(
    group: &super::data_parallel::GroupHandle,
    run_dir: &Path,
) -> anyhow::Result<Option<(u64, PathBuf)>> {
    let rank = super::data_parallel::rank_of(group);
    let own = if rank == 0 {
        retention::newest_checkpoint(run_dir)?
    } else {
        None
    };
    let into = run_dir.join(super::data_parallel::SHARED_CHECKPOINT_DIR);
    let shared = super::data_parallel::share_checkpoint(
        group,
        own.as_ref().map(|(_, dir)| dir.as_path()),
        &into,
    )?;
    if !shared {
        bail!("--resume: rank 0's run directory has no checkpoint to resume from");
    }
    Ok(match own {
        Some(found) => Some(found),
        None => {
            let state = semboost_diffusion::checkpoint::read_meta(&into)?;
            Some((state.step, into))
        }
    })
}

/// The dataset directory: `[data] dir` (relative to the config file), or the embedded dataset
/// generated (and enhanced) once into the run directory.
fn prepare_data(data: &DataConfig, base: &Path, run_dir: &Path) -> anyhow::Result<PathBuf> {
    if let Some(dir) = &data.dir {
        return Ok(base.join(dir));
    }
    let synth = data
        .synth
        .as_ref()
        .context("[data] needs `dir` or `synth`")?;
    let root = run_dir.join("data");
    let raw = root.join("synth");
    let enhanced = root.join("enhanced");
    let wanted = if synth.enhance { &enhanced } else { &raw };
    if wanted.join("all.txt").is_file() {
        return Ok(wanted.clone());
    }
    std::fs::create_dir_all(&root).with_context(|| format!("cannot create {}", root.display()))?;
    if !raw.join("all.txt").is_file() {
        write_synth(synth, data.max_motion_length, &raw)?;
    }
    if synth.enhance {
        let options = semboost_enhance::enhance::dataset::DatasetOptions {
            augment_rotations: synth.augment_rotations,
            ..Default::default()
        };
        semboost_enhance::enhance::dataset::enhance_dataset(
            &raw,
            &enhanced,
            &options,
            |_, _, _| {},
        )
        .with_context(|| format!("enhancing {}", raw.display()))?;
    }
    Ok(wanted.clone())
}

/// Generates the embedded dataset; the demo mix keeps every clip within the `window` frames the
/// batches are padded to.
fn write_synth(synth: &SynthSource, window: usize, out: &Path) -> anyhow::Result<()> {
    let config = semboost_enhance::synth::SynthConfig {
        clips: synth.clips,
        seed: synth.seed,
        threads: 0,
    };
    let cancel = AtomicBool::new(false);
    let mix = synth.mix.for_window(window);
    semboost_enhance::synth::write_dataset_mix(out, &config, mix, &|_| {}, &cancel)
        .with_context(|| format!("generating the embedded dataset into {}", out.display()))?;
    Ok(())
}

fn fresh(
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: semboost_diffusion::NoiseSchedule,
    device: Device,
) -> anyhow::Result<(Trainer<Model>, Option<CaptionTokenizer>, f64)> {
    let tokenizer = if config.text.kind.is_frozen() {
        None
    } else {
        let tokenizer_config = CaptionTokenizerConfig::new()
            .with_vocab_size(config.text.vocab_size)
            .with_min_frequency(config.text.min_frequency)
            .with_canonical_subjects(config.text.canonical_subjects);
        Some(CaptionTokenizer::train(
            &data.captions(),
            &tokenizer_config,
        )?)
    };
    // burn initialises weights from the backend's RNG: seed it so a config gives one model.
    device.seed(config.train.seed);
    let vocab = tokenizer.as_ref().map_or(0, CaptionTokenizer::vocab_size);
    let model = TextDenoiser::init(config, vocab, &device)?;
    let trainer = Trainer::new(
        model,
        schedule,
        config.train.clone(),
        data.samples.len(),
        device,
    )?;
    Ok((trainer, tokenizer, 0.0))
}

/// A new run whose weights and tokenizer come from the checkpoint `dir`.
fn warm_start(
    dir: &Path,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: semboost_diffusion::NoiseSchedule,
    device: Device,
) -> anyhow::Result<(Trainer<Model>, Option<CaptionTokenizer>, f64)> {
    let loaded = LoadedModel::load(dir, &device)
        .with_context(|| format!("--init-from {}", dir.display()))?;
    let (had_rule, wants_rule) = (
        loaded.config.text.canonical_subjects,
        config.text.canonical_subjects,
    );
    // The subject rule may be switched on for fine-tuning (the vocabulary stays), not off.
    let saved_text = TextSpec {
        canonical_subjects: wants_rule,
        ..loaded.config.text.clone()
    };
    if loaded.config.model != config.model || saved_text != config.text {
        bail!(
            "--init-from {}: the checkpoint's [model] or [text] table differs from the config's; fine-tuning keeps the architecture",
            dir.display()
        );
    }
    if had_rule && !wants_rule {
        bail!(
            "--init-from {}: the checkpoint reads captions with [text] canonical_subjects = true; the config must keep it",
            dir.display()
        );
    }
    let tokenizer = match config.text.kind.is_frozen() {
        true => None,
        false if wants_rule && !had_rule => Some(loaded.tokenizer.with_canonical_subjects()?),
        false => Some(loaded.tokenizer),
    };
    // Dropout draws from the backend's RNG, as the fresh run's initialisation does.
    device.seed(config.train.seed);
    let trainer = Trainer::new(
        loaded.model,
        schedule,
        config.train.clone(),
        data.samples.len(),
        device,
    )?;
    Ok((trainer, tokenizer, 0.0))
}

fn resume(
    dir: &Path,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: semboost_diffusion::NoiseSchedule,
    device: Device,
) -> anyhow::Result<(Trainer<Model>, Option<CaptionTokenizer>, f64)> {
    let saved =
        ExperimentConfig::from_file(&dir.join(semboost_diffusion::checkpoint::CONFIG_FILE))?;
    // The device list may change between runs: the global batch, and so every number, stays.
    let same_train = semboost_diffusion::TrainConfig {
        devices: config.train.devices.clone(),
        ..saved.train.clone()
    } == config.train;
    if saved.model != config.model
        || saved.text != config.text
        || !same_train
        || saved.diffusion != config.diffusion
    {
        bail!(
            "{}: the checkpoint was trained with a different [model], [text], [diffusion] or [train] table; resume with its own config.toml",
            dir.display()
        );
    }
    let tokenizer = if config.text.kind.is_frozen() {
        None
    } else {
        Some(CaptionTokenizer::from_file(&dir.join(TOKENIZER_FILE))?)
    };
    let vocab = tokenizer.as_ref().map_or(0, CaptionTokenizer::vocab_size);
    let model = TextDenoiser::init(config, vocab, &device)?;
    let trainer = Trainer::resume(model, schedule, config.train.clone(), device, dir)?;
    if trainer.state().data_order.len != data.samples.len() {
        bail!(
            "{}: the run was started on {} samples but the data now has {}",
            dir.display(),
            trainer.state().data_order.len,
            data.samples.len()
        );
    }
    let seconds = read_meta(dir)
        .ok()
        .and_then(|m| m.train_seconds)
        .unwrap_or(0.0);
    Ok((trainer, tokenizer, seconds))
}

/// Bookkeeping of one `train` invocation: log, progress bar, checkpoints.
struct Session {
    config: ExperimentConfig,
    run_dir: PathBuf,
    tokenizer: Option<CaptionTokenizer>,
    stats: semboost_enhance::dataset::FeatureStats,
    /// The log; only rank 0 of a data-parallel group writes one.
    log: Option<std::fs::File>,
    /// Whether this process writes the log and checkpoints (rank 0, or no group).
    primary: bool,
    bar: ProgressBar,
    started: Instant,
    past_seconds: f64,
    loss_sum: f64,
    loss_count: u64,
    best: Option<f32>,
    last_saved: u64,
    git_revision: Option<String>,
    stop: Arc<AtomicBool>,
}

impl Session {
    fn new(
        config: &ExperimentConfig,
        run_dir: &Path,
        tokenizer: Option<CaptionTokenizer>,
        stats: semboost_enhance::dataset::FeatureStats,
        past_seconds: f64,
        quiet: bool,
        trainer: &Trainer<Model>,
        primary: bool,
    ) -> anyhow::Result<Self> {
        std::fs::create_dir_all(run_dir)
            .with_context(|| format!("cannot create {}", run_dir.display()))?;
        let done = trainer.steps_done();
        let log = if primary {
            Some(open_log(&run_dir.join(LOG_FILE), done)?)
        } else {
            None
        };
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(config.train.max_steps)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:30} {pos}/{len} steps  {msg}  {per_sec}  elapsed {elapsed_precise}  eta {eta_precise}",
            )
            .expect("static progress template"),
        );
        bar.set_position(done);
        bar.reset_eta();
        let best = read_meta(&run_dir.join(BEST_DIR))
            .ok()
            .and_then(|m| m.mean_loss);
        // Ctrl-C: finish the current step, write a checkpoint, stop.
        let stop = super::interrupt::ctrl_c_flag();
        Ok(Self {
            config: config.clone(),
            run_dir: run_dir.to_path_buf(),
            tokenizer,
            stats,
            log,
            primary,
            bar,
            started: Instant::now(),
            past_seconds,
            loss_sum: 0.0,
            loss_count: 0,
            best,
            last_saved: done,
            git_revision: git_revision(),
            stop,
        })
    }

    fn train(&mut self, mut trainer: Trainer<Model>, source: &mut Source) -> anyhow::Result<()> {
        let mut failure: Option<anyhow::Error> = None;
        let result = trainer.run(source, &mut |t, stats| match self.observe(t, stats) {
            Ok(flow) => flow,
            Err(e) => {
                failure = Some(e);
                ControlFlow::Break(())
            }
        });
        self.bar.finish_and_clear();
        if let Some(e) = failure {
            return Err(e);
        }
        match result {
            Err(
                e @ (DiffusionError::NonFiniteLoss { .. }
                | DiffusionError::NonFiniteGradient { .. }),
            ) => {
                let kept = retention::newest_checkpoint(&self.run_dir)?
                    .map(|(s, d)| format!("the last good checkpoint is {} (step {s})", d.display()))
                    .unwrap_or_else(|| "no checkpoint was written yet".into());
                bail!("training stopped: {e}; {kept}");
            }
            Err(e) => return Err(e.into()),
            Ok(()) => {}
        }
        if trainer.steps_done() > self.last_saved {
            self.checkpoint(&trainer)?;
        }
        let seconds = self.past_seconds + self.started.elapsed().as_secs_f64();
        let written = if self.primary {
            format!(
                "checkpoints in {}",
                self.run_dir.join(retention::CHECKPOINTS_DIR).display()
            )
        } else {
            "rank 0 wrote the checkpoints".to_string()
        };
        eprintln!(
            "done: {} steps, last loss {}, {:.1} s of training; {written}",
            trainer.steps_done(),
            trainer
                .state()
                .last_loss
                .map(|l| format!("{l:.5}"))
                .unwrap_or_else(|| "-".into()),
            seconds,
        );
        Ok(())
    }

    fn observe(
        &mut self,
        trainer: &Trainer<Model>,
        stats: &StepStats,
    ) -> anyhow::Result<ControlFlow<()>> {
        let done = stats.step + 1;
        self.loss_sum += stats.loss as f64;
        self.loss_count += 1;
        if done.is_multiple_of(self.config.run.log_every) {
            let line = serde_json::json!({
                "step": done,
                "loss": stats.loss,
                "lr": stats.lr,
                "grad_norm": stats.grad_norm,
                "seconds": self.past_seconds + self.started.elapsed().as_secs_f64(),
            });
            if let Some(log) = &mut self.log {
                writeln!(log, "{line}").context("cannot append to the training log")?;
                log.flush().context("cannot flush the training log")?;
            }
        }
        self.bar.set_position(done);
        self.bar
            .set_message(format!("loss {:.4}  lr {:.2e}", stats.loss, stats.lr));
        let stop = self.stop.load(Ordering::Relaxed);
        if done.is_multiple_of(self.config.run.checkpoint_every) || stop {
            self.checkpoint(trainer)?;
        }
        Ok(if stop {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        })
    }

    fn checkpoint(&mut self, trainer: &Trainer<Model>) -> anyhow::Result<()> {
        let step = trainer.steps_done();
        if !self.primary {
            // Rank 0 writes the group's checkpoints: every rank holds the same weights.
            self.last_saved = step;
            return Ok(());
        }
        let mean = (self.loss_count > 0).then(|| (self.loss_sum / self.loss_count as f64) as f32);
        let mut meta = CheckpointMeta::new(step, trainer.state().last_loss, mean);
        meta.git_revision = self.git_revision.clone();
        meta.train_seconds = Some(self.past_seconds + self.started.elapsed().as_secs_f64());
        let dir = retention::step_dir(&self.run_dir, step);
        save_checkpoint(
            &dir,
            trainer,
            &self.config,
            self.tokenizer.as_ref(),
            &self.stats,
            &meta,
        )?;
        if let Some(m) = mean {
            if self.best.is_none_or(|b| m < b) {
                save_checkpoint(
                    &self.run_dir.join(BEST_DIR),
                    trainer,
                    &self.config,
                    self.tokenizer.as_ref(),
                    &self.stats,
                    &meta,
                )?;
                self.best = Some(m);
            }
        }
        retention::prune(&self.run_dir, self.config.run.keep_last)?;
        self.loss_sum = 0.0;
        self.loss_count = 0;
        self.last_saved = step;
        Ok(())
    }
}

/// Opens the log for appending, first dropping lines of steps after `resumed_step` (a killed run
/// may have logged steps that the resumed run repeats).
fn open_log(path: &Path, resumed_step: u64) -> anyhow::Result<std::fs::File> {
    if path.is_file() {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let kept: String = text
            .lines()
            .filter(|line| {
                serde_json::from_str::<serde_json::Value>(line)
                    .ok()
                    .and_then(|v| v["step"].as_u64())
                    .is_some_and(|s| s <= resumed_step)
            })
            .map(|l| format!("{l}\n"))
            .collect();
        semboost_enhance::io::atomic_write_bytes(path, kept.as_bytes())
            .with_context(|| format!("cannot rewrite {}", path.display()))?;
    }
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))
}

fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Says how many clips gave no training sample and why (the length filter drops clips as the
/// reference does; an unreadable or corrupt clip is named, up to a few per reason).
fn report_skipped(skipped: &[(String, String)]) {
    const EXAMPLES: usize = 3;
    let mut by_reason: std::collections::BTreeMap<&str, Vec<&str>> = Default::default();
    for (id, reason) in skipped {
        // A file error starts with its path; group on what follows so one cause is one line.
        let cause = reason.rsplit_once(": ").map_or(reason.as_str(), |(_, c)| c);
        by_reason.entry(cause).or_default().push(id);
    }
    for (reason, ids) in by_reason {
        let shown: Vec<&str> = ids.iter().take(EXAMPLES).copied().collect();
        let more = ids.len().saturating_sub(EXAMPLES);
        let tail = if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        };
        eprintln!(
            "warning: {} clip(s) skipped: {reason} ({}{tail})",
            ids.len(),
            shown.join(", ")
        );
    }
}
