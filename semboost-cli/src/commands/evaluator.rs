//! `semboost evaluator train --dataset DIR --out DIR`: trains our own T2M evaluator
//! (contrastive text/motion co-embeddings, `semboost_eval::data::train_evaluator_on_dataset`)
//! on a HumanML3D-layout dataset, for `semboost eval`. Word features are hashed word vectors,
//! not GloVe (see `semboost_eval::data::word_features`). Ctrl-C stops after the current step
//! and still writes the evaluator trained so far.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::bail;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use semboost_eval::data::{
    train_evaluator_on_dataset, DatasetEvaluator, DatasetTrainingOptions, EvalSetOptions,
    WordFeatureSpec, DEFAULT_EVALUATOR_BATCH, DEFAULT_EVALUATOR_MAX_MOTION_LENGTH,
    DEFAULT_WORD_DIM,
};
use semboost_eval::evaluator::EvaluatorTrainingConfig;

use super::eval::SplitArg;

/// Our own T2M evaluator.
#[derive(Args, Debug)]
pub struct EvaluatorArgs {
    #[command(subcommand)]
    pub command: EvaluatorCommand,
}

/// Evaluator subcommands.
#[derive(Subcommand, Debug)]
pub enum EvaluatorCommand {
    /// Train an evaluator on a HumanML3D-layout dataset.
    Train(EvaluatorTrainArgs),
}

/// Train an evaluator.
#[derive(Args, Debug)]
pub struct EvaluatorTrainArgs {
    /// HumanML3D-layout dataset directory.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Output evaluator directory (written atomically; replaced if it exists).
    #[arg(long)]
    pub out: PathBuf,
    /// Optimiser steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: usize,
    /// Pairs per batch (the reference's 32).
    #[arg(long, default_value_t = DEFAULT_EVALUATOR_BATCH)]
    pub batch_size: usize,
    /// Split to train on.
    #[arg(long, value_enum, default_value_t = SplitArg::Train)]
    pub split: SplitArg,
    /// Hidden width of the movement, text and co-embedding layers (the reference's 512; the
    /// motion GRU gets twice this).
    #[arg(long, default_value_t = 512)]
    pub width: usize,
    /// Co-embedding width (default: --width).
    #[arg(long)]
    pub coemb: Option<usize>,
    /// Word-vector width (GloVe's 300).
    #[arg(long, default_value_t = DEFAULT_WORD_DIM)]
    pub word_dim: usize,
    /// Adam learning rate (the reference's 1e-4).
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    /// Padded length / longest crop (the reference's 196).
    #[arg(long, default_value_t = DEFAULT_EVALUATOR_MAX_MOTION_LENGTH)]
    pub max_motion_length: usize,
    /// Seed of the weights, word vectors, batches and crops.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: EvaluatorArgs) -> anyhow::Result<()> {
    match args.command {
        EvaluatorCommand::Train(a) => train(a),
    }
}

fn train(args: EvaluatorTrainArgs) -> anyhow::Result<()> {
    if args.width == 0 || args.word_dim == 0 || args.coemb == Some(0) {
        bail!("--width, --coemb and --word-dim must be ≥ 1");
    }
    DatasetEvaluator::check_output_dir(&args.out)?;
    let device = crate::backend::device()?;
    device.seed(args.seed);
    let device = device.autodiff();
    let sizes = EvaluatorTrainingConfig::new(0, args.word_dim)
        .with_movement_hidden(args.width)
        .with_movement_latent(args.width)
        .with_text_hidden(args.width)
        .with_motion_hidden(2 * args.width)
        .with_coemb(args.coemb.unwrap_or(args.width))
        .with_lr(args.lr)
        .with_seed(args.seed);
    let words = WordFeatureSpec::Hashed {
        dim: args.word_dim,
        seed: args.seed,
    };
    let options = DatasetTrainingOptions {
        split: args.split.into(),
        set: EvalSetOptions::default(),
        batch_size: args.batch_size,
        steps: args.steps,
        max_motion_length: args.max_motion_length,
        seed: args.seed,
    };
    let stop = super::interrupt::ctrl_c_flag();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.steps as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} steps  {msg}  {per_sec}  elapsed {elapsed_precise}  eta {eta_precise}",
        )
        .expect("static progress template"),
    );
    let started = Instant::now();
    let trained = train_evaluator_on_dataset(
        &args.dataset,
        sizes,
        words,
        &options,
        &device,
        &mut |step| {
            bar.set_position(step.step as u64);
            bar.set_message(format!(
                "loss {:.3} (pos {:.3}, neg {:.3})",
                step.losses.total(),
                step.losses.positive,
                step.losses.negative
            ));
            super::interrupt::continue_unless(&stop)
        },
    );
    bar.finish_and_clear();
    let trained = trained?;
    trained.evaluator.save(&args.out)?;
    println!(
        "wrote {}: evaluator trained {} steps on {} samples in {:.1} s, final loss {:.4} (mean of the last steps); word features: hashed vectors ({} wide), not GloVe",
        args.out.display(),
        trained.steps,
        trained.samples,
        started.elapsed().as_secs_f64(),
        trained.final_loss,
        args.word_dim
    );
    Ok(())
}
