//! `semboost coordinator --port PORT`: the coordinator of a data-parallel group (burn's
//! collective orchestrator) as its own process, for when rank 0 should not host it
//! (`semboost train … --external-coordinator`). Runs until Ctrl-C.

use clap::Args;

/// Run the coordinator of a data-parallel training group.
#[derive(Args, Debug)]
pub struct CoordinatorArgs {
    /// Port to listen on; the ranks' --coordinator is HOST:PORT.
    #[arg(long, default_value_t = 29500)]
    pub port: u16,
    /// Interface to listen on: loopback (ranks on this machine) unless told otherwise; an
    /// interface's address, or 0.0.0.0 for all, when ranks run on other machines.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: std::net::IpAddr,
}

#[cfg(feature = "collective")]
pub fn run(args: CoordinatorArgs) -> anyhow::Result<()> {
    eprintln!(
        "coordinator listening on {}:{} (Ctrl-C to stop)",
        args.host, args.port
    );
    semboost_collective::run_coordinator(args.host, args.port)?;
    Ok(())
}

#[cfg(not(feature = "collective"))]
pub fn run(_args: CoordinatorArgs) -> anyhow::Result<()> {
    anyhow::bail!("coordinator: this semboost was built without data-parallel training; rebuild with `--features collective`")
}
