//! `semboost`: the command-line front end of the semboost crates.
//!
//! Each subcommand lives in its own module under `commands/` and only parses arguments,
//! calls library crates and reports; the math belongs to the libraries (docs/design.md §CLI).

mod backend;
mod commands;

use clap::Parser;

/// `semboost --version`: the crate version and the model it carries.
static VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    format!(
        "{}\nmodel: {}",
        env!("CARGO_PKG_VERSION"),
        semboost_diffusion::pipeline::SHIPPED_MODEL
    )
});

/// SemanticBoost text-to-motion in Rust.
#[derive(Parser, Debug)]
#[command(name = "semboost", version = VERSION.as_str(), about)]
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
    command: commands::Command,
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
            // One clear line saying what and where (docs/design.md §CLI); the chain carries the file.
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
