//! `semboost eval-control --suite configs/eval/control_suite.toml [--checkpoint DIR]`: the
//! spatial-control evaluation of issue #40 (control error, trajectories off by > 50 cm, foot
//! skating with and without the targets), as Markdown and JSON. The suite, the generation and
//! the metrics are `semboost_eval::control_suite`'s.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use semboost_diffusion::LoadedModel;
use semboost_eval::control_suite::{run_control_suite, ControlSuite};
use semboost_motion::limits::MAX_SAMPLES;

use super::sampling_args::SamplingArgs;

/// Score spatial control on a suite of held-out paths and keyframes.
#[derive(Args, Debug)]
pub struct EvalControlArgs {
    /// The suite (TOML, `[[case]]` tables: prompt, frames, path / waypoints / keyframes).
    #[arg(long)]
    pub suite: PathBuf,
    /// Checkpoint directory (default: the shipped demo model).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Samples per case (each with and without its targets).
    #[arg(long, default_value_t = 3)]
    pub samples: usize,
    /// Score the joints as the model made them (no foot-contact cleanup, for both the
    /// controlled and the uncontrolled motions).
    #[arg(long)]
    pub raw_joints: bool,
    /// Also write each case's targets as `DIR/<case>.npy` ((T, 22, 3), NaN = free), for
    /// `generate --control` and the yardstick (models/check_motion.py --control).
    #[arg(long, value_name = "DIR")]
    pub write_targets: Option<PathBuf>,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub sampling: SamplingArgs,
}

pub fn run(args: EvalControlArgs) -> anyhow::Result<()> {
    if args.samples == 0 || args.samples > MAX_SAMPLES {
        bail!("--samples {} is outside 1..={MAX_SAMPLES}", args.samples);
    }
    if let Some(json) = &args.json {
        semboost_motion::io::check_extension(json, "--json", &["json"])?;
        semboost_motion::io::check_output_path(json)?;
    }
    args.sampling.check()?;
    let suite = ControlSuite::read(&args.suite)?;
    if let Some(dir) = &args.write_targets {
        return write_targets(&suite, dir);
    }
    let dir = semboost_diffusion::pipeline::checkpoint_or_default(args.checkpoint.as_deref())?;
    let mut model = LoadedModel::load(&dir, &crate::backend::device()?)?;
    if args.raw_joints {
        model.cleanup = None;
    }
    let sampler = args.sampling.config(&model);
    let report = run_control_suite(&model, &suite, args.samples, &sampler, &mut |case| {
        eprintln!("case {case}");
    })?;
    print!("{}", report.markdown());
    if let Some(json) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        semboost_motion::io::atomic_write_bytes(json, text.as_bytes())?;
        println!("wrote {}", json.display());
    }
    Ok(())
}

/// Every case's targets as `dir/<case>.npy` (a new or empty directory).
fn write_targets(suite: &ControlSuite, dir: &std::path::Path) -> anyhow::Result<()> {
    semboost_motion::io::check_new_dataset_dir(dir)?;
    std::fs::create_dir_all(dir)?;
    for case in &suite.case {
        let targets = case.targets().map_err(anyhow::Error::msg)?;
        let path = dir.join(format!("{}.npy", case.name));
        let shape = [targets.frames(), semboost_motion::skeleton::JOINTS, 3];
        semboost_motion::io::npy::write_f32_with_nan(&path, &shape, &targets.to_array())?;
        println!("wrote {} ({:?})", path.display(), case.prompt);
    }
    Ok(())
}
