//! `semboost metrics`: the T2M metrics from precomputed evaluator embeddings
//! (`semboost_eval::metrics`; issue #8 item 4).

use anyhow::{bail, Context, Result};
use clap::Args;
use semboost_eval::metrics::{
    evaluate_t2m, Embeddings, RepeatedEmbeddings, T2mInputs, T2mMetrics, T2mOptions,
    DIVERSITY_TIMES, MM_TIMES, T2M_BATCH_SIZE,
};
use semboost_motion::io::npy::read_array;
use std::path::{Path, PathBuf};

/// Arguments of `semboost metrics`.
#[derive(Args, Debug)]
pub struct MetricsArgs {
    /// Ground-truth motion embeddings, (N_gt, D) float32 .npy.
    #[arg(long)]
    pub gt_motion: PathBuf,
    /// Generated motion embeddings, (N, D); row i generated from caption i.
    #[arg(long)]
    pub gen_motion: PathBuf,
    /// Text embeddings of the generation captions, (N, D).
    #[arg(long)]
    pub gen_text: PathBuf,
    /// Repeated generations for MultiModality, (texts, repeats, D).
    #[arg(long)]
    pub mm: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// R-precision batch size (the protocol's 32).
    #[arg(long, default_value_t = T2M_BATCH_SIZE)]
    pub batch_size: usize,
    /// Diversity pairs (the protocol's 300).
    #[arg(long, default_value_t = DIVERSITY_TIMES)]
    pub diversity_times: usize,
    /// MultiModality pairs per text (the protocol's 10).
    #[arg(long, default_value_t = MM_TIMES)]
    pub mm_times: usize,
    /// Seed of the Diversity/MultiModality index draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

fn read_matrix(path: &Path) -> Result<Embeddings> {
    let array = read_array(path)?;
    let [rows, dim] = array.shape[..] else {
        bail!(
            "{}: expected a (samples, dim) matrix, got shape {:?}",
            path.display(),
            array.shape
        );
    };
    Embeddings::new(path.display().to_string(), rows, dim, array.data)
        .with_context(|| format!("{}", path.display()))
}

fn read_repeated(path: &Path) -> Result<RepeatedEmbeddings> {
    let array = read_array(path)?;
    let [texts, repeats, dim] = array.shape[..] else {
        bail!(
            "{}: expected (texts, repeats, dim), got shape {:?}",
            path.display(),
            array.shape
        );
    };
    RepeatedEmbeddings::new(path.display().to_string(), texts, repeats, dim, array.data)
        .with_context(|| format!("{}", path.display()))
}

fn print_table(m: &T2mMetrics) {
    println!("samples used      {}", m.n_used);
    let retry = if m.fid.eps_retry {
        "  (singular covariance: ε retry)"
    } else {
        ""
    };
    println!("FID               {:.6}{retry}", m.fid.fid);
    println!(
        "R-precision       top-1 {:.4}  top-2 {:.4}  top-3 {:.4}",
        m.r_precision[0], m.r_precision[1], m.r_precision[2]
    );
    println!("MM-Dist           {:.6}", m.matching_score);
    println!("Diversity         {:.6}", m.diversity);
    match m.multimodality {
        Some(mm) => println!("MultiModality     {mm:.6}"),
        None => println!("MultiModality     - (no --mm)"),
    }
}

/// Runs `semboost metrics`.
pub fn run(args: MetricsArgs) -> Result<()> {
    let gt = read_matrix(&args.gt_motion)?;
    let gen_motion = read_matrix(&args.gen_motion)?;
    let gen_text = read_matrix(&args.gen_text)?;
    let mm = args.mm.as_deref().map(read_repeated).transpose()?;
    let options = T2mOptions {
        batch_size: args.batch_size,
        diversity_times: args.diversity_times,
        mm_times: args.mm_times,
        seed: args.seed,
        ..T2mOptions::default()
    };
    let inputs = T2mInputs {
        gt_motion: &gt,
        gen_text: &gen_text,
        gen_motion: &gen_motion,
        mm_motion: mm.as_ref(),
    };
    let metrics = evaluate_t2m(inputs, &options).context("computing T2M metrics")?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&metrics)?);
    } else {
        print_table(&metrics);
    }
    Ok(())
}
