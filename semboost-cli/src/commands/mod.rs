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
pub mod evaluator;
pub mod features;
pub mod forward;
pub mod generate;
pub mod import;
pub mod interrupt;
pub mod joints;
pub mod long_motion;
pub mod metrics;
pub mod model_info;
pub mod motion_input;
pub mod motion_output;
pub mod render;
pub mod sampling_args;
pub mod serve;
pub mod synth;
pub mod train;

use crate::Command;

/// Dispatches a parsed subcommand to its module.
pub fn run(command: Command) -> anyhow::Result<()> {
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
        Command::Generate(args) => generate::run(args),
        Command::Edit(args) => edit::run(args),
        Command::Metrics(args) => metrics::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Import(args) => import::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Coordinator(args) => coordinator::run(args),
    }
}
