//! `semboost dataset check DIR`: validates a HumanML3D-layout directory and prints clips,
//! captions, frames, hours and every problem found (`--json` for machines). Exits non-zero
//! when any problem is found.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use semboost_motion::dataset::{check_dataset_with_progress, CheckReport};

#[derive(Args, Debug)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: DatasetCommand,
}

#[derive(Subcommand, Debug)]
pub enum DatasetCommand {
    /// Validate a dataset directory (new_joints/, new_joint_vecs/, texts/, Mean/Std, splits).
    Check(CheckArgs),
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Dataset root directory.
    pub dir: PathBuf,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    match args.command {
        DatasetCommand::Check(check) => run_check(check),
    }
}

fn run_check(args: CheckArgs) -> anyhow::Result<()> {
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template("checking {bar:40} {pos}/{len} clips ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let report = check_dataset_with_progress(&args.dir, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    if !report.is_ok() {
        anyhow::bail!(
            "{}: {} problem(s) found",
            args.dir.display(),
            report.problems.len()
        );
    }
    Ok(())
}

fn print_report(report: &CheckReport) {
    println!("dataset   {}", report.root.display());
    println!("clips     {}", report.clips);
    println!("captions  {}", report.captions);
    println!("frames    {}", report.frames);
    println!("hours     {:.2}", report.hours);
    let splits: Vec<String> = report
        .splits
        .iter()
        .map(|s| format!("{} {}", s.name, s.clips))
        .collect();
    println!(
        "splits    {}",
        if splits.is_empty() {
            "none".into()
        } else {
            splits.join(", ")
        }
    );
    println!(
        "rotations {}",
        if report.has_rotations { "yes" } else { "no" }
    );
    println!("269       {}", if report.has_269 { "yes" } else { "no" });
    println!("problems  {}", report.problems.len());
    for p in &report.problems {
        println!("  {p}");
    }
}
