//! One training run as `semboost train` and a library user drive it: how its trainer starts
//! ([`start_trainer`]: fresh, fine-tuned from a checkpoint, or resumed), and the bookkeeping
//! around [`Trainer::run`] ([`TrainingRun`]): the JSONL log of loss and learning rate, periodic
//! atomic checkpoints keeping the last K and the best, and a stop flag (Ctrl-C) that finishes the
//! current step and writes a checkpoint. A NaN loss stops the run with the step number; the last
//! good checkpoint stays. In a data-parallel group only the primary rank writes.

use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use burn::tensor::Device;
use semboost_model::text::{CaptionTokenizer, CaptionTokenizerConfig};
use semboost_motion::dataset::FeatureStats;

use crate::checkpoint::retention::{self, BEST_DIR};
use crate::checkpoint::{
    read_meta, save_checkpoint, CheckpointMeta, ExperimentConfig, TextDenoiser, TextSpec,
    CONFIG_FILE, TOKENIZER_FILE,
};
use crate::data::MotionData;
use crate::error::{DiffusionError, Result};
use crate::pipeline::LoadedModel;
use crate::schedule::NoiseSchedule;
use crate::train::config::TrainConfig;
use crate::train::step::StepStats;
use crate::train::trainer::{BatchSource, Trainer};

/// Name of the JSONL log inside the run directory.
pub const LOG_FILE: &str = "log.jsonl";

/// Where a run's weights come from.
#[derive(Clone, Copy, Debug)]
pub enum StartFrom<'a> {
    /// New weights from the config's seed, a tokenizer trained on the captions.
    Fresh,
    /// A new run (fresh optimiser, schedule and EMA) from a checkpoint's weights and tokenizer:
    /// fine-tuning. Its `[model]` and `[text]` tables must equal the config's.
    InitFrom(&'a Path),
    /// The run continues from this checkpoint of its own (same config).
    Resume(&'a Path),
}

/// A trainer ready to run, with what its checkpoints need.
pub struct StartedRun {
    pub trainer: Trainer<TextDenoiser>,
    /// The learned encoder's vocabulary (`None` with a frozen encoder).
    pub tokenizer: Option<CaptionTokenizer>,
    /// Training time of the run so far (a resumed run's earlier sessions).
    pub past_seconds: f64,
}

/// The trainer of `config` on `data`, started as `start` says, on `device` (an autodiff one).
pub fn start_trainer(
    start: StartFrom<'_>,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: NoiseSchedule,
    device: Device,
) -> Result<StartedRun> {
    match start {
        StartFrom::Fresh => fresh(config, data, schedule, device),
        StartFrom::InitFrom(dir) => warm_start(dir, config, data, schedule, device),
        StartFrom::Resume(dir) => resume(dir, config, data, schedule, device),
    }
}

fn fresh(
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: NoiseSchedule,
    device: Device,
) -> Result<StartedRun> {
    let tokenizer = if config.text.kind.is_frozen() {
        None
    } else {
        let tokenizer_config = CaptionTokenizerConfig::new()
            .with_vocab_size(config.text.vocab_size)
            .with_min_frequency(config.text.min_frequency)
            .with_canonical_subjects(config.text.canonical_subjects);
        Some(
            CaptionTokenizer::train(&data.captions(), &tokenizer_config)
                .map_err(|e| DiffusionError::Data(Box::new(e)))?,
        )
    };
    // burn initialises weights from the backend's RNG: seed it so a config gives one model.
    device.seed(config.train.seed);
    let vocab = tokenizer.as_ref().map_or(0, CaptionTokenizer::vocab_size);
    let model = TextDenoiser::init(config, vocab, &device)?;
    new_run(model, tokenizer, config, data, schedule, device)
}

/// A run from step 0 of `model`: fresh optimiser, schedule position and EMA.
fn new_run(
    model: TextDenoiser,
    tokenizer: Option<CaptionTokenizer>,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: NoiseSchedule,
    device: Device,
) -> Result<StartedRun> {
    let trainer = Trainer::new(
        model,
        schedule,
        config.train.clone(),
        data.samples.len(),
        device,
    )?;
    Ok(StartedRun {
        trainer,
        tokenizer,
        past_seconds: 0.0,
    })
}

/// A new run whose weights and tokenizer come from the checkpoint `dir`.
fn warm_start(
    dir: &Path,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: NoiseSchedule,
    device: Device,
) -> Result<StartedRun> {
    let init_from =
        |message: &str| DiffusionError::input(format!("--init-from {}: {message}", dir.display()));
    let loaded = LoadedModel::load(dir, &device)?;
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
        return Err(init_from("the checkpoint's [model] or [text] table differs from the config's; fine-tuning keeps the architecture"));
    }
    if had_rule && !wants_rule {
        return Err(init_from("the checkpoint reads captions with [text] canonical_subjects = true; the config must keep it"));
    }
    let tokenizer = match config.text.kind.is_frozen() {
        true => None,
        false if wants_rule && !had_rule => Some(
            loaded
                .tokenizer
                .with_canonical_subjects()
                .map_err(|e| DiffusionError::Data(Box::new(e)))?,
        ),
        false => Some(loaded.tokenizer),
    };
    // Dropout draws from the backend's RNG, as the fresh run's initialisation does.
    device.seed(config.train.seed);
    new_run(loaded.model, tokenizer, config, data, schedule, device)
}

fn resume(
    dir: &Path,
    config: &ExperimentConfig,
    data: &MotionData,
    schedule: NoiseSchedule,
    device: Device,
) -> Result<StartedRun> {
    let saved = ExperimentConfig::from_file(&dir.join(CONFIG_FILE))?;
    // The device list may change between runs: the global batch, and so every number, stays.
    let same_train = TrainConfig {
        devices: config.train.devices.clone(),
        ..saved.train.clone()
    } == config.train;
    if saved.model != config.model
        || saved.text != config.text
        || !same_train
        || saved.diffusion != config.diffusion
    {
        return Err(DiffusionError::checkpoint(
            dir,
            "the checkpoint was trained with a different [model], [text], [diffusion] or [train] table; resume with its own config.toml",
        ));
    }
    let tokenizer = if config.text.kind.is_frozen() {
        None
    } else {
        let path = dir.join(TOKENIZER_FILE);
        Some(CaptionTokenizer::from_file(&path).map_err(|e| DiffusionError::checkpoint(&path, e))?)
    };
    let vocab = tokenizer.as_ref().map_or(0, CaptionTokenizer::vocab_size);
    let model = TextDenoiser::init(config, vocab, &device)?;
    let trainer = Trainer::resume(model, schedule, config.train.clone(), device, dir)?;
    if trainer.state().data_order.len != data.samples.len() {
        return Err(DiffusionError::checkpoint(
            dir,
            format!(
                "the run was started on {} samples but the data now has {}",
                trainer.state().data_order.len,
                data.samples.len()
            ),
        ));
    }
    let past_seconds = read_meta(dir)
        .ok()
        .and_then(|m| m.train_seconds)
        .unwrap_or(0.0);
    Ok(StartedRun {
        trainer,
        tokenizer,
        past_seconds,
    })
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Optimiser steps done in all (earlier sessions of a resumed run included).
    pub steps_done: u64,
    pub last_loss: Option<f32>,
    /// Training time in all, seconds.
    pub seconds: f64,
    /// The stop flag ended the run before `max_steps` (a checkpoint of the last step was
    /// written).
    pub interrupted: bool,
}

/// Bookkeeping of one run: log, checkpoints, the best checkpoint, the stop flag.
pub struct TrainingRun {
    config: ExperimentConfig,
    run_dir: PathBuf,
    tokenizer: Option<CaptionTokenizer>,
    stats: FeatureStats,
    /// The log; only the primary rank of a data-parallel group writes one.
    log: Option<std::fs::File>,
    /// Whether this process writes the log and checkpoints (rank 0, or no group).
    primary: bool,
    started: Instant,
    past_seconds: f64,
    loss_sum: f64,
    loss_count: u64,
    best: Option<f32>,
    last_saved: u64,
    git_revision: Option<String>,
    stop: Arc<AtomicBool>,
}

impl TrainingRun {
    /// Bookkeeping for `started` in `run_dir` (created if missing; the log is opened and any
    /// lines of steps after the trainer's are dropped; a killed run's temporary checkpoint
    /// directories are removed). `stop` ends the run after the step in
    /// progress, with a checkpoint.
    pub fn new(
        config: &ExperimentConfig,
        run_dir: &Path,
        started: &StartedRun,
        stats: FeatureStats,
        primary: bool,
        stop: Arc<AtomicBool>,
    ) -> Result<Self> {
        std::fs::create_dir_all(run_dir).map_err(|e| file_error(run_dir, "cannot create it", e))?;
        let done = started.trainer.steps_done();
        let log = if primary {
            retention::remove_stale_temporaries(run_dir)?;
            Some(open_log(&run_dir.join(LOG_FILE), done)?)
        } else {
            None
        };
        let best = read_meta(&run_dir.join(BEST_DIR))
            .ok()
            .and_then(|m| m.mean_loss);
        Ok(Self {
            config: config.clone(),
            run_dir: run_dir.to_path_buf(),
            tokenizer: started.tokenizer.clone(),
            stats,
            log,
            primary,
            started: Instant::now(),
            past_seconds: started.past_seconds,
            loss_sum: 0.0,
            loss_count: 0,
            best,
            last_saved: done,
            git_revision: git_revision(),
            stop,
        })
    }

    /// Trains until `max_steps` or the stop flag, calling `on_step` after every step (a
    /// progress bar), checkpointing as `[run]` says and once more at the end.
    pub fn train<S>(
        &mut self,
        mut trainer: Trainer<TextDenoiser>,
        source: &mut S,
        on_step: &mut dyn FnMut(&StepStats),
    ) -> Result<RunSummary>
    where
        S: BatchSource<TextDenoiser>,
    {
        let mut failure: Option<DiffusionError> = None;
        let mut interrupted = false;
        let result = trainer.run(source, &mut |t, stats| {
            on_step(stats);
            match self.observe(t, stats) {
                Ok(flow) => {
                    interrupted |= flow.is_break();
                    flow
                }
                Err(e) => {
                    failure = Some(e);
                    ControlFlow::Break(())
                }
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        result?;
        if trainer.steps_done() > self.last_saved {
            self.checkpoint(&trainer)?;
        }
        Ok(RunSummary {
            steps_done: trainer.steps_done(),
            last_loss: trainer.state().last_loss,
            seconds: self.seconds(),
            interrupted,
        })
    }

    fn seconds(&self) -> f64 {
        self.past_seconds + self.started.elapsed().as_secs_f64()
    }

    fn observe(
        &mut self,
        trainer: &Trainer<TextDenoiser>,
        stats: &StepStats,
    ) -> Result<ControlFlow<()>> {
        let done = stats.step + 1;
        self.loss_sum += stats.loss as f64;
        self.loss_count += 1;
        if done.is_multiple_of(self.config.run.log_every) {
            self.log_step(done, stats)?;
        }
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

    fn log_step(&mut self, done: u64, stats: &StepStats) -> Result<()> {
        let line = serde_json::json!({
            "step": done,
            "loss": stats.loss,
            "lr": stats.lr,
            "grad_norm": stats.grad_norm,
            "seconds": self.seconds(),
        });
        let path = self.run_dir.join(LOG_FILE);
        if let Some(log) = &mut self.log {
            writeln!(log, "{line}")
                .and_then(|()| log.flush())
                .map_err(|e| file_error(&path, "cannot append to the training log", e))?;
        }
        Ok(())
    }

    fn checkpoint(&mut self, trainer: &Trainer<TextDenoiser>) -> Result<()> {
        let step = trainer.steps_done();
        if !self.primary {
            // Rank 0 writes the group's checkpoints: every rank holds the same weights.
            self.last_saved = step;
            return Ok(());
        }
        let mean = (self.loss_count > 0).then(|| (self.loss_sum / self.loss_count as f64) as f32);
        let mut meta = CheckpointMeta::new(step, trainer.state().last_loss, mean);
        meta.git_revision = self.git_revision.clone();
        meta.train_seconds = Some(self.seconds());
        let dir = retention::step_dir(&self.run_dir, step);
        self.save(&dir, trainer, &meta)?;
        if let Some(m) = mean {
            if self.best.is_none_or(|b| m < b) {
                self.save(&self.run_dir.join(BEST_DIR), trainer, &meta)?;
                self.best = Some(m);
            }
        }
        retention::prune(&self.run_dir, self.config.run.keep_last)?;
        self.loss_sum = 0.0;
        self.loss_count = 0;
        self.last_saved = step;
        Ok(())
    }

    fn save(
        &self,
        dir: &Path,
        trainer: &Trainer<TextDenoiser>,
        meta: &CheckpointMeta,
    ) -> Result<()> {
        save_checkpoint(
            dir,
            trainer,
            &self.config,
            self.tokenizer.as_ref(),
            &self.stats,
            meta,
        )
    }
}

fn file_error(path: &Path, what: &str, e: std::io::Error) -> DiffusionError {
    DiffusionError::File {
        path: path.to_path_buf(),
        message: format!("{what}: {e}"),
    }
}

/// Opens the log for appending, first dropping lines of steps after `resumed_step` (a killed run
/// may have logged steps that the resumed run repeats).
fn open_log(path: &Path, resumed_step: u64) -> Result<std::fs::File> {
    if path.is_file() {
        let text =
            std::fs::read_to_string(path).map_err(|e| file_error(path, "cannot read it", e))?;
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
        semboost_motion::io::atomic_write_bytes(path, kept.as_bytes())
            .map_err(|e| file_error(path, "cannot rewrite it", e))?;
    }
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| file_error(path, "cannot open it", e))
}

/// The git revision of the working directory, recorded in every checkpoint's `meta.json`.
fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}
