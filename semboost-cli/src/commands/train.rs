//! `semboost train --config FILE.toml [--resume | --init-from CHECKPOINT]`: trains a denoiser +
//! text encoder on a HumanML3D-layout dataset (or the embedded procedural one). The run —
//! data, start, log, checkpoints, the stop on Ctrl-C — is the library's
//! ([`semboost_diffusion::train::run`]); this module parses flags, shows a progress bar and
//! joins a data-parallel group with `--nodes` ([`super::data_parallel`]): rank 0 writes the log
//! and checkpoints, and `--resume` sends rank 0's newest checkpoint to every rank. An
//! interrupted run exits non-zero and says where it stopped.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use burn::tensor::Device;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::retention;
use semboost_diffusion::checkpoint::{
    load_frozen_encoder, resolve_weights, ExperimentConfig, FrozenConditioner, LearnedConditioner,
    TextConditioner,
};
use semboost_diffusion::data::{prepare_dataset, MotionData, MotionSource};
use semboost_diffusion::train::{start_trainer, RunSummary, StartFrom, TrainingRun};
use semboost_diffusion::DiffusionError;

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
    let rank_args = super::data_parallel::RankArgs {
        config: &args.config,
        resume: args.resume,
        init_from: args.init_from.as_deref(),
    };
    device_ranks.spawn(&rank_args, &args.data_parallel, &run_dir)?;
    let data_dir = prepare_dataset(&config.data, &base, &run_dir)?;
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
    let start = match (&newest, args.resume) {
        (Some((_, dir)), true) => StartFrom::Resume(dir),
        (None, true) => bail!("--resume: {} has no checkpoint to resume from", run_dir.display()),
        (Some((step, dir)), false) => bail!(
            "{} already holds a checkpoint (step {step}, {}); pass --resume to continue it or --out for a new run",
            run_dir.display(),
            dir.display()
        ),
        (None, false) => match &args.init_from {
            Some(dir) => StartFrom::InitFrom(dir),
            None => StartFrom::Fresh,
        },
    };
    let mut started =
        start_trainer(start, &config, &data, schedule, device).with_context(|| match start {
            StartFrom::InitFrom(dir) => format!("--init-from {}", dir.display()),
            _ => format!("run {}", run_dir.display()),
        })?;
    let conditioner = match (&frozen, &started.tokenizer) {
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
        super::data_parallel::join_trainer(&mut started.trainer, g)?;
    }
    let stats = data.stats.clone();
    let clips = data.samples.len();
    let mut source = MotionSource::new(data, conditioner, &config.data);
    // Ctrl-C: finish the current step, write a checkpoint, stop.
    let stop = super::interrupt::ctrl_c_flag();
    let mut run = TrainingRun::new(&config, &run_dir, &started, stats, rank == 0, stop)?;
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
    let bar = steps_bar(&config, started.trainer.steps_done(), args.quiet);
    let result = run.train(started.trainer, &mut source, &mut |stats| {
        bar.set_position(stats.step + 1);
        bar.set_message(format!("loss {:.4}  lr {:.2e}", stats.loss, stats.lr));
    });
    bar.finish_and_clear();
    let summary = result.map_err(|e| stopped(e, &run_dir))?;
    if let Some(g) = group {
        super::data_parallel::leave(g);
    }
    device_ranks.finish()?;
    report_done(&summary, &run_dir, rank == 0)
}

/// The training bar, at the step the run starts from (hidden with `--quiet`).
fn steps_bar(config: &ExperimentConfig, done: u64, quiet: bool) -> ProgressBar {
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
    bar
}

/// A run that stopped on a non-finite loss or gradient names its last good checkpoint.
fn stopped(e: DiffusionError, run_dir: &Path) -> anyhow::Error {
    match e {
        DiffusionError::NonFiniteLoss { .. } | DiffusionError::NonFiniteGradient { .. } => {
            let kept = match retention::newest_checkpoint(run_dir) {
                Ok(Some((s, d))) => {
                    format!("the last good checkpoint is {} (step {s})", d.display())
                }
                _ => "no checkpoint was written yet".into(),
            };
            anyhow::anyhow!("training stopped: {e}; {kept}")
        }
        other => other.into(),
    }
}

/// The last line of a run; an interrupted run is an error (exit ≠ 0) saying where it stopped.
fn report_done(summary: &RunSummary, run_dir: &Path, primary: bool) -> anyhow::Result<()> {
    let written = if primary {
        format!(
            "checkpoints in {}",
            run_dir.join(retention::CHECKPOINTS_DIR).display()
        )
    } else {
        "rank 0 wrote the checkpoints".to_string()
    };
    let loss = summary
        .last_loss
        .map(|l| format!("{l:.5}"))
        .unwrap_or_else(|| "-".into());
    if summary.interrupted {
        bail!(
            "interrupted at step {}, last loss {loss}, {:.1} s of training; {written} (--resume continues)",
            summary.steps_done,
            summary.seconds
        );
    }
    eprintln!(
        "done: {} steps, last loss {loss}, {:.1} s of training; {written}",
        summary.steps_done, summary.seconds,
    );
    Ok(())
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
