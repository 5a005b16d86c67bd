//! `semboost model-info --config FILE`: builds the denoiser a TOML config describes
//! (`[model]` table: `arch` preset + overrides) and prints its parameter counts per component
//! and its analytic forward FLOPs.

use std::path::PathBuf;

use clap::Args;
use semboost_model::params::{forward_flops, param_report};
use semboost_model::{DenoiserConfig, DenoiserSpec};

/// Frames and word tokens of the reported FLOP count (HumanML3D padding, CLIP context).
const REPORT_FRAMES: usize = 196;
const REPORT_WORDS: usize = 77;

/// Arguments of `semboost model-info`.
#[derive(Args, Debug)]
pub struct ModelInfoArgs {
    /// TOML file with a `[model]` table (or a bare model table).
    #[arg(long)]
    pub config: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: ModelInfoArgs) -> anyhow::Result<()> {
    let spec = DenoiserSpec::from_toml_file(&args.config)?;
    let config = spec.resolve()?;
    let model = config.init(&crate::backend::device()?)?;
    let report = param_report(&model);
    let flops = forward_flops(&config, 1, REPORT_FRAMES, REPORT_WORDS);
    if args.json {
        let out = serde_json::json!({
            "config": args.config,
            "arch": spec.arch,
            "model": config,
            "params": report,
            "forward_gflops_per_sample_196_frames": flops / 1e9,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let family = match &config {
        DenoiserConfig::Mdm(_) => "mdm",
        DenoiserConfig::Camd(_) => "camd family",
    };
    println!("{} ({:?}, {family})", args.config.display(), spec.arch);
    for (name, count) in &report.components {
        println!("  {name:<30} {count:>12}");
    }
    println!("  {:<30} {:>12}", "trainable", report.trainable);
    println!("  {:<30} {:>12}", "fixed (RoPE tables)", report.fixed);
    println!("  {:<30} {:>12}", "total stored", report.total);
    println!(
        "  forward: {:.2} GFLOP per sample ({REPORT_FRAMES} frames, {REPORT_WORDS} words)",
        flops / 1e9
    );
    Ok(())
}
