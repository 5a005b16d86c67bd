//! `semboost eval --checkpoint DIR --evaluator DIR --dataset DIR`: generates for every sample
//! of a split with one or more trained checkpoints, embeds real and generated motions and the
//! captions with an evaluator (one `semboost evaluator train` wrote, or the reference's official
//! T2M evaluator files, told apart by `semboost_eval::data::EvaluatorSource`), and writes the
//! paper's Table 1 (+ Table 2's TS/HOS/LFS) as Markdown and JSON (`semboost_eval::report`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::retention::newest_checkpoint;
use semboost_diffusion::data::CaptionChoice;
use semboost_diffusion::LoadedModel;
use semboost_diffusion::{Respacing, SamplerConfig};
use semboost_eval::data::{EvalSet, EvalSetOptions, EvaluatorSource};
use semboost_eval::metrics::DIVERSITY_TIMES;
use semboost_eval::report::{
    paper_effects, run_evaluation, CheckpointGenerator, EvalRunOptions, ModelUnderTest,
    MultiModalityOptions, ReportSettings, DEFAULT_MAX_EVAL_LENGTH, DEFAULT_MM_REPEATS,
    DEFAULT_MM_TEXTS, DEFAULT_REPLICATIONS,
};
use semboost_motion::dataset::Split;

use super::sampling_args::SamplerArg;

/// A dataset split.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SplitArg {
    Train,
    Val,
    Test,
    All,
}

impl From<SplitArg> for Split {
    fn from(s: SplitArg) -> Self {
        match s {
            SplitArg::Train => Split::Train,
            SplitArg::Val => Split::Val,
            SplitArg::Test => Split::Test,
            SplitArg::All => Split::All,
        }
    }
}

/// Which caption variant prompts a model.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum PromptArg {
    /// Enhanced variants for models trained on `captions = "enhanced"`, original otherwise.
    Auto,
    /// The dataset's own captions.
    Original,
    /// The enhanced variants (where the dataset has them).
    Enhanced,
}

/// Evaluate checkpoints on a dataset split.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Checkpoint directory, or a run directory (its newest checkpoint); repeat for a table.
    #[arg(long, required = true)]
    pub checkpoint: Vec<PathBuf>,
    /// Row label per --checkpoint (default: the run's name).
    #[arg(long)]
    pub name: Vec<String>,
    /// Evaluator: a directory `semboost evaluator train` wrote, or the official T2M evaluator
    /// as text-to-motion lays it out: `checkpoints/t2m` with `text_mot_match/model/finest.tar`
    /// and `Comp_v6_KLD01/meta/{mean,std}.npy` (a flat folder with `finest.tar`, `mean.npy`,
    /// `std.npy` works too). The official one reads the POS tags of the dataset's
    /// `texts/*.txt` lines.
    #[arg(long)]
    pub evaluator: PathBuf,
    /// GloVe folder of the official evaluator (`our_vab_data.npy`, `our_vab_words.pkl`,
    /// `our_vab_idx.pkl`); default: `glove/` beside `checkpoints/` (`--evaluator`'s `../../glove`)
    /// or inside `--evaluator`.
    #[arg(long)]
    pub glove: Option<PathBuf>,
    /// HumanML3D-layout dataset directory.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Split to evaluate.
    #[arg(long, value_enum, default_value_t = SplitArg::Test)]
    pub split: SplitArg,
    /// Replications (the protocol's 20).
    #[arg(long, default_value_t = DEFAULT_REPLICATIONS)]
    pub replications: usize,
    /// Denoising steps (respaced).
    #[arg(long, default_value_t = semboost_diffusion::sampling::DEFAULT_STEPS)]
    pub steps: usize,
    /// Reverse process.
    #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
    pub sampler: SamplerArg,
    /// Classifier-free guidance scale (1 = conditional model alone).
    #[arg(long, default_value_t = semboost_diffusion::sampling::DEFAULT_GUIDANCE)]
    pub guidance: f32,
    /// Prompt captions.
    #[arg(long, value_enum, default_value_t = PromptArg::Auto)]
    pub captions: PromptArg,
    /// Also compute MultiModality (expensive: texts × repeats more generations).
    #[arg(long)]
    pub multimodality: bool,
    /// MultiModality texts.
    #[arg(long, default_value_t = DEFAULT_MM_TEXTS)]
    pub mm_texts: usize,
    /// MultiModality generations per text.
    #[arg(long, default_value_t = DEFAULT_MM_REPEATS)]
    pub mm_repeats: usize,
    /// Diversity pairs (clamped below the samples used).
    #[arg(long, default_value_t = DIVERSITY_TIMES)]
    pub diversity_times: usize,
    /// Longest evaluated crop in frames (also capped by each model's window).
    #[arg(long, default_value_t = DEFAULT_MAX_EVAL_LENGTH)]
    pub max_length: usize,
    /// Evaluate only the first N samples of the split (after the length sort).
    #[arg(long)]
    pub max_clips: Option<usize>,
    /// Motions per sampler batch.
    #[arg(long, default_value_t = 64)]
    pub batch_size: usize,
    /// Seed of captions, crops, order and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write `<OUT>.md` and `<OUT>.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the JSON report instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A run directory's newest checkpoint, or the directory itself.
fn resolve_checkpoint(dir: &Path) -> anyhow::Result<PathBuf> {
    if dir.join("config.toml").is_file() {
        return Ok(dir.to_path_buf());
    }
    match newest_checkpoint(dir)? {
        Some((_, ckpt)) => Ok(ckpt),
        None if dir.is_dir() => bail!(
            "{}: neither a checkpoint (no config.toml) nor a run directory with checkpoints/",
            dir.display()
        ),
        None => bail!("{}: checkpoint directory not found", dir.display()),
    }
}

fn row_name(model: &LoadedModel, dir: &Path) -> String {
    Path::new(&model.config.run.out_dir)
        .file_name()
        .or_else(|| dir.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}

fn caption_name(choice: CaptionChoice) -> &'static str {
    match choice {
        CaptionChoice::Original => "original",
        CaptionChoice::Enhanced => "enhanced",
        CaptionChoice::All => "all",
    }
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    if !args.name.is_empty() && args.name.len() != args.checkpoint.len() {
        bail!(
            "{} --name values for {} --checkpoint values; give one per checkpoint or none",
            args.name.len(),
            args.checkpoint.len()
        );
    }
    let device = crate::backend::device()?;
    let source = EvaluatorSource::detect(&args.evaluator, args.glove.as_deref())
        .with_context(|| format!("--evaluator {}", args.evaluator.display()))?;
    let evaluator = source
        .load(&device)
        .with_context(|| format!("--evaluator {}", args.evaluator.display()))?;
    let set = EvalSet::load(
        &args.dataset,
        args.split.into(),
        &EvalSetOptions {
            max_clips: args.max_clips,
            ..EvalSetOptions::default()
        },
    )?;
    let mut models = Vec::with_capacity(args.checkpoint.len());
    for dir in &args.checkpoint {
        let dir = resolve_checkpoint(dir)?;
        models.push((LoadedModel::load(&dir, &device)?, dir));
    }
    if args.captions == PromptArg::Enhanced && !set.has_enhanced_captions() {
        bail!(
            "--captions enhanced: {} has no enhanced caption lines (run `semboost enhance --dataset` first)",
            args.dataset.display()
        );
    }
    let sampler = SamplerConfig {
        kind: args.sampler.into(),
        eta: 0.0,
        respacing: Respacing::Steps(args.steps),
        guidance_scale: semboost_diffusion::guidance::guidance_scale(args.guidance),
        clip_denoised: false,
        seed: args.seed,
    };
    let generators: Vec<CheckpointGenerator<'_>> = models
        .iter()
        .map(|(model, _)| CheckpointGenerator {
            model,
            sampler: sampler.clone(),
            batch_size: args.batch_size,
        })
        .collect();
    let under_test: Vec<ModelUnderTest<'_>> = models
        .iter()
        .zip(&generators)
        .enumerate()
        .map(|(i, ((model, dir), generator))| {
            let trained_on = model.config.data.captions;
            ModelUnderTest {
                name: args
                    .name
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| row_name(model, dir)),
                generator,
                enhanced_prompts: match args.captions {
                    PromptArg::Auto => trained_on == CaptionChoice::Enhanced,
                    PromptArg::Original => false,
                    PromptArg::Enhanced => true,
                },
                arch: serde_json::to_value(model.config.model.arch)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string)),
                captions: Some(caption_name(trained_on).to_string()),
            }
        })
        .collect();
    let options = EvalRunOptions {
        replications: args.replications,
        seed: args.seed,
        max_length: args.max_length,
        diversity_times: args.diversity_times,
        multimodality: args.multimodality.then_some(MultiModalityOptions {
            texts: args.mm_texts,
            repeats: args.mm_repeats,
        }),
    };
    let settings = ReportSettings {
        dataset: args.dataset.display().to_string(),
        split: format!("{:?}", args.split).to_lowercase(),
        evaluator: format!("{}; {}", source.describe(), evaluator.words.describe()),
        generation: format!(
            "{:?} {} steps, guidance {}, prompts {:?}",
            args.sampler, args.steps, args.guidance, args.captions
        )
        .to_lowercase(),
        ..ReportSettings::default()
    };
    let stop = super::interrupt::ctrl_c_flag();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} motions  {msg}  elapsed {elapsed_precise}  eta {eta_precise}",
        )
        .expect("static progress template"),
    );
    let report = run_evaluation(
        &set,
        &evaluator,
        &under_test,
        &options,
        settings,
        &mut |p| {
            bar.set_length(p.total as u64);
            bar.set_position(p.done as u64);
            bar.set_message(p.stage);
            super::interrupt::continue_unless(&stop)
        },
    );
    bar.finish_and_clear();
    let report = report?;
    if let Some(out) = &args.out {
        let (md, json) = report.write(out)?;
        eprintln!("wrote {} and {}", md.display(), json.display());
    }
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.markdown_table());
        for check in paper_effects(&report.models) {
            println!(
                "{}: {} {} {:.3} → {} {:.3} ({}{})",
                check.claim,
                check.metric,
                check.baseline,
                check.baseline_value,
                check.candidate,
                check.candidate_value,
                if check.improves {
                    "better"
                } else {
                    "not better"
                },
                if check.clear {
                    ", intervals disjoint"
                } else {
                    ""
                }
            );
        }
    }
    Ok(())
}
