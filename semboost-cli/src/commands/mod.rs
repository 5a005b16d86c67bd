//! Subcommand implementations, one module each.

pub mod bench;
pub mod bvh;
pub mod coordinator;
pub mod data_parallel;
pub mod dataset;
pub mod edit;
pub mod encode;
pub mod enhance;
pub mod eval;
pub mod eval_control;
pub mod evaluator;
pub mod features;
pub mod forward;
pub mod generate;
pub mod generate_args;
pub mod import;
pub mod interrupt;
pub mod joints;
pub mod long_motion;
pub mod metrics;
pub mod model_info;
pub mod motion_input;
pub mod progress;
pub mod render;
pub mod sampling_args;
pub mod serve;
pub mod synth;
pub mod train;

use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum Command {
    // One variant per subcommand; keep the list sorted by issue order. Each variant's argument
    // struct lives in `commands/<name>.rs` next to its `run` function.
    /// Joints (T, 22, 3) to HumanML3D 263 features, or 269 features with joint rotations.
    Features(features::FeaturesArgs),
    /// Features (263 or 269, optionally batched) back to joints.
    Joints(joints::JointsArgs),
    /// Dataset directory tools (`dataset check DIR`).
    Dataset(dataset::DatasetArgs),
    /// Semantic Enhancement: append what the motion shows to its caption (one clip or a dataset).
    Enhance(enhance::EnhanceArgs),
    /// Procedural text-motion dataset in the HumanML3D layout.
    Synth(synth::SynthArgs),
    /// BVH export (joints or features → .bvh) and import (.bvh → joints + rotations).
    Bvh(bvh::BvhArgs),
    /// Animated stick-figure GIF and keyframe strip PNG of a motion.
    Render(render::RenderArgs),
    /// Text embeddings of captions (MiniLM, CLIP or a learned encoder) as .npy.
    Encode(encode::EncodeArgs),
    /// Debug forward of a denoiser reference fixture: writes cond/uncond/guided x0 outputs.
    Forward(forward::ForwardArgs),
    /// Parameter counts and FLOPs of the denoiser a TOML config describes.
    ModelInfo(model_info::ModelInfoArgs),
    /// Train a denoiser + learned text encoder from a TOML config (resumable).
    Train(train::TrainArgs),
    /// Our own T2M evaluator: `evaluator train --dataset DIR --out DIR`.
    Evaluator(evaluator::EvaluatorArgs),
    /// Evaluate checkpoints on a dataset split: paper Table 1 (+ TS/HOS/LFS) as Markdown + JSON.
    Eval(eval::EvalArgs),
    /// Score spatial control (trajectories, waypoints, keyframes) on a suite of held-out cases.
    EvalControl(eval_control::EvalControlArgs),
    /// Generate motions from text with a checkpoint (the shipped demo model by default).
    Generate(generate_args::GenerateArgs),
    /// Edit a motion: regenerate what --keep-frames / --keep-joints leave free (in-betweening,
    /// body-part editing).
    Edit(edit::EditArgs),
    /// T2M metrics (FID, R-precision, MM-Dist, Diversity, MultiModality) from embeddings.
    Metrics(metrics::MetricsArgs),
    /// Headline timings (denoiser forwards, sampler, generation, training step, GEMM) vs PyTorch.
    Bench(bench::BenchArgs),
    /// Released SemanticBoost / MDM checkpoints → a semboost checkpoint directory.
    Import(import::ImportArgs),
    /// A local web page (and JSON API): type a prompt, watch the motion in 3D, download it.
    Serve(serve::ServeArgs),
    /// The coordinator of a data-parallel training group (`train --nodes … --external-coordinator`).
    Coordinator(coordinator::CoordinatorArgs),
}

/// Dispatches a parsed subcommand to its module. The server and the coordinator stop on Ctrl-C
/// through tokio's handler; every other command gets the process's ([`interrupt`]).
pub fn run(command: Command) -> anyhow::Result<()> {
    if !matches!(command, Command::Serve(_) | Command::Coordinator(_)) {
        interrupt::install();
    }
    match command {
        Command::Features(args) => features::run(args),
        Command::Joints(args) => joints::run(args),
        Command::Dataset(args) => dataset::run(args),
        Command::Enhance(args) => enhance::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Bvh(args) => bvh::run(args),
        Command::Render(args) => render::run(args),
        Command::Encode(args) => encode::run(args),
        Command::Forward(args) => forward::run(args),
        Command::ModelInfo(args) => model_info::run(args),
        Command::Train(args) => train::run(args),
        Command::Evaluator(args) => evaluator::run(args),
        Command::Eval(args) => eval::run(args),
        Command::EvalControl(args) => eval_control::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Edit(args) => edit::run(args),
        Command::Metrics(args) => metrics::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Import(args) => import::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Coordinator(args) => coordinator::run(args),
    }
}
