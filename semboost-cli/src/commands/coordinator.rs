//! `semboost coordinator --port PORT`: the coordinator of a data-parallel group (burn's
//! collective orchestrator) as its own process, for when rank 0 should not host it
//! (`semboost train … --external-coordinator`). Runs until Ctrl-C.

use clap::Args;

/// Run the coordinator of a data-parallel training group.
#[derive(Args, Debug)]
pub struct CoordinatorArgs {
    /// Port to listen on (all interfaces); the ranks' --coordinator is HOST:PORT.
    #[arg(long, default_value_t = 29500)]
    pub port: u16,
}

#[cfg(feature = "collective")]
pub fn run(args: CoordinatorArgs) -> anyhow::Result<()> {
    eprintln!(
        "coordinator listening on port {} (Ctrl-C to stop)",
        args.port
    );
    semboost_collective::run_coordinator(args.port)?;
    Ok(())
}

#[cfg(not(feature = "collective"))]
pub fn run(_args: CoordinatorArgs) -> anyhow::Result<()> {
    anyhow::bail!("coordinator: this semboost was built without data-parallel training; rebuild with `--features collective`")
}
