//! `semboost`: the command-line front end of the semboost crates.
//!
//! Each subcommand lives in its own module under `commands/` and only parses arguments,
//! calls library crates and reports; the math belongs to the libraries (DESIGN.md §CLI).

mod backend;
mod commands;
mod render;
mod shipped_model;

use clap::{Parser, Subcommand};

/// SemanticBoost text-to-motion in Rust.
#[derive(Parser, Debug)]
#[command(name = "semboost", version = shipped_model::VERSION, about)]
struct Cli {
    /// Tensor backend: cpu (burn's flex, the default), ndarray, wgpu or cuda[:N] (the GPU
    /// backends if compiled in: --features wgpu / cuda).
    #[arg(
        long,
        global = true,
        default_value = "cpu",
        value_name = "cpu|ndarray|wgpu|cuda[:N]"
    )]
    device: semboost_model::DeviceKind,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    // One variant per subcommand; keep the list sorted by issue order. Each variant's argument
    // struct lives in `commands/<name>.rs` next to its `run` function.
    /// Joints (T, 22, 3) to HumanML3D 263 features, or 269 features with joint rotations.
    Features(commands::features::FeaturesArgs),
    /// Features (263 or 269, optionally batched) back to joints.
    Joints(commands::joints::JointsArgs),
    /// Dataset directory tools (`dataset check DIR`).
    Dataset(commands::dataset::DatasetArgs),
    /// Semantic Enhancement: append what the motion shows to its caption (one clip or a dataset).
    Enhance(commands::enhance::EnhanceArgs),
    /// Procedural text-motion dataset in the HumanML3D layout.
    Synth(commands::synth::SynthArgs),
    /// BVH export (joints or features → .bvh) and import (.bvh → joints + rotations).
    Bvh(commands::bvh::BvhArgs),
    /// Animated stick-figure GIF and keyframe strip PNG of a motion.
    Render(commands::render::RenderArgs),
    /// Text embeddings of captions (MiniLM, CLIP or a learned encoder) as .npy.
    Encode(commands::encode::EncodeArgs),
    /// Debug forward of a denoiser reference fixture: writes cond/uncond/guided x0 outputs.
    Forward(commands::forward::ForwardArgs),
    /// Parameter counts and FLOPs of the denoiser a TOML config describes.
    ModelInfo(commands::model_info::ModelInfoArgs),
    /// Train a denoiser + learned text encoder from a TOML config (resumable).
    Train(commands::train::TrainArgs),
    /// Our own T2M evaluator: `evaluator train --dataset DIR --out DIR`.
    Evaluator(commands::evaluator::EvaluatorArgs),
    /// Evaluate checkpoints on a dataset split: paper Table 1 (+ TS/HOS/LFS) as Markdown + JSON.
    Eval(commands::eval::EvalArgs),
    /// Generate motions from text with a checkpoint (the shipped demo model by default).
    Generate(commands::generate::GenerateArgs),
    /// Edit a motion: regenerate what --keep-frames / --keep-joints leave free (in-betweening,
    /// body-part editing).
    Edit(commands::edit::EditArgs),
    /// T2M metrics (FID, R-precision, MM-Dist, Diversity, MultiModality) from embeddings.
    Metrics(commands::metrics::MetricsArgs),
    /// Headline timings (denoiser forwards, sampler, generation, training step, GEMM) vs PyTorch.
    Bench(commands::bench::BenchArgs),
    /// Released SemanticBoost / MDM checkpoints → a semboost checkpoint directory.
    Import(commands::import::ImportArgs),
    /// A local web page (and JSON API): type a prompt, watch the motion in 3D, download it.
    Serve(commands::serve::ServeArgs),
    /// The coordinator of a data-parallel training group (`train --nodes … --external-coordinator`).
    Coordinator(commands::coordinator::CoordinatorArgs),
}

/// Reuses freed tensor buffers instead of mapping fresh pages for every op: page faults of
/// `semboost bench --only camd_forward` drop from ≈ 82 k to ≈ 2.7 k.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `mi_option_purge_delay` in mimalloc 2's and 3's `mi_option_e` (`mimalloc.h`).
const MI_OPTION_PURGE_DELAY: std::ffi::c_int = 15;

extern "C" {
    /// mimalloc's option setter (linked in with the allocator; the crate does not wrap it).
    fn mi_option_set(option: std::ffi::c_int, value: std::ffi::c_long);
}

/// Keeps freed pages committed. By default mimalloc hands pages unused for 10 ms back to the
/// OS, and a sampling loop, whose buffers come and go every few milliseconds, then faults and
/// zeroes them again: 8.7 k page faults in `semboost bench --only camd_forward_unrelated
/// --reps 20` (≈ 5 % of a forward in `perf`), 0.7 k without purging. The process's memory
/// stays at its peak working set instead.
fn keep_freed_pages() {
    // SAFETY: a plain setter of a global option, called before any other thread exists.
    unsafe { mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
}

fn main() -> std::process::ExitCode {
    keep_freed_pages();
    let cli = Cli::parse();
    backend::select(cli.device);
    match commands::run(cli.command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            // One clear line saying what and where (DESIGN.md §CLI); the chain carries the file.
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
