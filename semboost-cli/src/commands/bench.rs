//! `semboost bench`: the headline timings of issue #9 (`semboost_benches::headline`) as a
//! table or as JSON, on the global `--device`.
//!

use anyhow::Context;
use clap::Args;
use semboost_benches::headline::{run_headline, BenchOptions};
use semboost_model::DeviceKind;

/// Arguments of `semboost bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Timed repetitions of each forward/step (the 50-step generation runs once).
    #[arg(long, default_value_t = 5)]
    pub reps: usize,
    /// Run only the timings whose names start with one of these prefixes (comma-separated,
    /// e.g. `camd,gemm`); all of them when absent.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
}

/// Runs `semboost bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let threads = configure_threads(args.threads)?;
    let device = crate::backend::device()?;
    let backend = match crate::backend::kind() {
        DeviceKind::Cpu => "flex".to_string(),
        other => other.to_string(),
    };
    let options = BenchOptions {
        reps: args.reps,
        only: args.only.clone(),
    };
    let report = run_headline(&options, &device, &backend, threads)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}

/// Sizes the global worker pool; returns the thread count in use.
fn configure_threads(threads: Option<usize>) -> anyhow::Result<usize> {
    if let Some(n) = threads {
        let max = semboost_motion::limits::MAX_THREADS;
        anyhow::ensure!(
            (1..=max).contains(&n),
            "--threads {n} is outside 1..={max} (limits::MAX_THREADS)"
        );
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("configuring the worker threads")?;
    }
    Ok(rayon::current_num_threads())
}
