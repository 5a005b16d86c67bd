//! The data-parallel flags of `semboost train` (issue #21): `--nodes N --node-rank R
//! --coordinator HOST:PORT` make this process one rank of a group that trains one model on one
//! global batch, through burn's collective (`semboost-collective`); rank 0 hosts the
//! coordinator unless `--external-coordinator` (then `semboost coordinator` runs it).

use std::net::{ToSocketAddrs, UdpSocket};
use std::sync::Arc;
#[cfg(feature = "collective")]
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Args;

/// Longest `--collective-timeout` accepted (a day): a limit, not a default.
#[cfg_attr(not(feature = "collective"), allow(dead_code))]
const MAX_TIMEOUT_S: f64 = 86_400.0;

/// Data-parallel training over processes and machines.
#[derive(Args, Debug, Clone)]
pub struct DataParallelArgs {
    /// Train as one of N processes (ranks), one per machine or device, each computing its
    /// share of every batch; the gradients are summed over all ranks every step.
    #[arg(long, value_name = "N", requires = "coordinator")]
    pub nodes: Option<u32>,
    /// This process's rank, 0..N. Rank 0 writes the log and the checkpoints and, unless
    /// --external-coordinator, hosts the coordinator.
    #[arg(long, value_name = "R", default_value_t = 0, requires = "nodes")]
    pub node_rank: u32,
    /// The coordinator's HOST:PORT, the same on every rank (rank 0 listens on PORT).
    #[arg(long, value_name = "HOST:PORT", requires = "nodes")]
    pub coordinator: Option<String>,
    /// The address at which the other ranks reach this one [default: the address of the
    /// interface that routes to the coordinator].
    #[arg(long, value_name = "HOST", requires = "nodes")]
    pub node_host: Option<String>,
    /// This rank's port for the gradients its peers download [default: the coordinator's
    /// port + 1 + rank].
    #[arg(long, value_name = "PORT", requires = "nodes")]
    pub data_port: Option<u16>,
    /// Longest wait for the other ranks, in seconds, in any one step: a rank that died or a
    /// broken network stops the others with an error after this.
    #[arg(long, value_name = "SECONDS", default_value_t = 300.0)]
    pub collective_timeout: f64,
    /// Rank 0 does not start the coordinator: one runs already (`semboost coordinator`).
    #[arg(long, requires = "nodes")]
    pub external_coordinator: bool,
}

/// This process's membership of a group once it joined.
#[cfg(feature = "collective")]
pub type GroupHandle = semboost_collective::Group;
/// Without the `collective` feature no group can be joined.
#[cfg(not(feature = "collective"))]
pub type GroupHandle = std::convert::Infallible;

/// Where a rank other than 0 unpacks rank 0's checkpoint for `--resume`, inside its run
/// directory.
pub const SHARED_CHECKPOINT_DIR: &str = ".checkpoint-from-rank-0";

/// This process's rank.
pub fn rank_of(group: &GroupHandle) -> u32 {
    #[cfg(feature = "collective")]
    return group.rank();
    #[cfg(not(feature = "collective"))]
    match *group {}
}

/// Makes `trainer` a rank of `group` (checks that all ranks agree first).
pub fn join_trainer<M>(
    trainer: &mut semboost_diffusion::Trainer<M>,
    group: &Arc<GroupHandle>,
) -> anyhow::Result<()>
where
    M: burn::module::Module + semboost_model::Denoiser + Sync,
{
    #[cfg(feature = "collective")]
    {
        trainer.join_group(group.clone())?;
        Ok(())
    }
    #[cfg(not(feature = "collective"))]
    {
        let _ = trainer;
        match **group {}
    }
}

/// [`semboost_diffusion::train::data_parallel::share_checkpoint`] over `group`.
pub fn share_checkpoint(
    group: &GroupHandle,
    dir: Option<&std::path::Path>,
    into: &std::path::Path,
) -> anyhow::Result<bool> {
    #[cfg(feature = "collective")]
    return Ok(semboost_diffusion::train::data_parallel::share_checkpoint(
        group, dir, into,
    )?);
    #[cfg(not(feature = "collective"))]
    {
        let _ = (dir, into);
        match *group {}
    }
}

/// Tells the coordinator this rank is done; a failure only warns (the training is complete).
pub fn leave(group: Arc<GroupHandle>) {
    #[cfg(feature = "collective")]
    if let Ok(group) = Arc::try_unwrap(group) {
        if let Err(e) = group.leave() {
            eprintln!("warning: {e}");
        }
    }
    #[cfg(not(feature = "collective"))]
    match *group {}
}

/// The validated group settings (checked before any work starts).
#[cfg(feature = "collective")]
pub type GroupPlan = semboost_collective::GroupConfig;
/// Without the `collective` feature there are no group settings.
#[cfg(not(feature = "collective"))]
pub type GroupPlan = std::convert::Infallible;

impl DataParallelArgs {
    /// Checks the flags and fills in the defaults; `None` without `--nodes`.
    #[cfg(feature = "collective")]
    pub fn plan(&self) -> anyhow::Result<Option<GroupPlan>> {
        let Some(nodes) = self.nodes else {
            return Ok(None);
        };
        let coordinator = self
            .coordinator
            .clone()
            .context("--nodes needs --coordinator HOST:PORT")?;
        let port = coordinator_port(&coordinator)?;
        if !(self.collective_timeout > 0.0 && self.collective_timeout <= MAX_TIMEOUT_S) {
            bail!(
                "--collective-timeout {}: expected 0 < seconds ≤ {MAX_TIMEOUT_S}",
                self.collective_timeout
            );
        }
        let data_port = match self.data_port {
            Some(p) => p,
            None => u16::try_from(port as u32 + 1 + self.node_rank)
                .ok()
                .context(
                "--data-port: the coordinator's port + 1 + rank is past 65535; give --data-port",
            )?,
        };
        let node_host = match &self.node_host {
            Some(host) => host.clone(),
            None => route_to(&coordinator).with_context(|| {
                format!("--node-host: cannot tell this machine's address towards {coordinator}; give --node-host")
            })?,
        };
        let config = semboost_collective::GroupConfig {
            nodes,
            rank: self.node_rank,
            coordinator,
            node_host,
            data_port,
            timeout: Duration::from_secs_f64(self.collective_timeout),
        };
        config.validate()?;
        Ok(Some(config))
    }

    /// Without the `collective` feature, `--nodes` is an error naming the feature.
    #[cfg(not(feature = "collective"))]
    pub fn plan(&self) -> anyhow::Result<Option<GroupPlan>> {
        if self.nodes.is_some() {
            bail!("--nodes: this semboost was built without data-parallel training; rebuild with `--features collective`");
        }
        Ok(None)
    }

    /// Joins the group `plan` describes, rank 0 first starting the coordinator (unless
    /// `--external-coordinator`).
    #[cfg(feature = "collective")]
    pub fn join(&self, plan: GroupPlan) -> anyhow::Result<Arc<GroupHandle>> {
        if plan.rank == 0 && !self.external_coordinator {
            let port = coordinator_port(&plan.coordinator)?;
            let host = coordinator_bind_host(&plan.coordinator)?;
            semboost_collective::spawn_coordinator(host, port)
                .context("--coordinator: rank 0 hosts the coordinator (pass --external-coordinator when `semboost coordinator` runs it)")?;
        }
        quiet_transport_panics();
        eprintln!(
            "rank {} of {}: joining through the coordinator {} (data port {}, up to {} s)",
            plan.rank,
            plan.nodes,
            plan.coordinator,
            plan.data_port,
            plan.timeout.as_secs_f64()
        );
        Ok(Arc::new(semboost_collective::Group::join(&plan)?))
    }

    /// Without the `collective` feature there is no plan to join.
    #[cfg(not(feature = "collective"))]
    pub fn join(&self, plan: GroupPlan) -> anyhow::Result<Arc<GroupHandle>> {
        match plan {}
    }
}

/// burn-collective's connection tasks (tokio worker threads) panic when a peer's socket closes,
/// e.g. when a rank died; the training thread then reports that as an error naming the step.
/// Their panics are one warning line each instead of a backtrace; other threads' panics keep
/// the default report.
#[cfg(feature = "collective")]
fn quiet_transport_panics() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let thread = std::thread::current();
        if thread.name().is_some_and(|n| n.starts_with("tokio-")) {
            let message = info
                .payload()
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| info.payload().downcast_ref::<&str>().copied())
                .unwrap_or("(no message)");
            eprintln!("warning: burn-collective connection task stopped: {message}");
        } else {
            default(info);
        }
    }));
}

/// The port of a `HOST:PORT` coordinator address.
#[cfg(feature = "collective")]
fn coordinator_port(coordinator: &str) -> anyhow::Result<u16> {
    semboost_collective::host_port(coordinator)
        .map_err(|problem| anyhow::anyhow!("--coordinator {problem}"))
}

/// The interface rank 0's coordinator listens on: the address `--coordinator` names (the other
/// ranks reach it there), so `127.0.0.1:PORT` stays on loopback; a host name is resolved.
#[cfg(feature = "collective")]
fn coordinator_bind_host(coordinator: &str) -> anyhow::Result<std::net::IpAddr> {
    let address = coordinator
        .to_socket_addrs()
        .with_context(|| format!("--coordinator: cannot resolve {coordinator}"))?
        .next()
        .with_context(|| format!("--coordinator: {coordinator} resolves to no address"))?;
    Ok(address.ip())
}

/// The local address of the interface the OS would use to reach `target` (no packet is sent).
#[cfg_attr(not(feature = "collective"), allow(dead_code))]
fn route_to(target: &str) -> anyhow::Result<String> {
    let address = target
        .to_socket_addrs()
        .with_context(|| format!("cannot resolve {target}"))?
        .next()
        .with_context(|| format!("{target} resolves to no address"))?;
    let socket = UdpSocket::bind(if address.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    })?;
    socket.connect(address)?;
    Ok(socket.local_addr()?.ip().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_route_to_loopback_is_loopback() {
        assert_eq!(route_to("127.0.0.1:29500").unwrap(), "127.0.0.1");
        assert!(route_to("no-such-host.invalid:1").is_err());
    }
}

/// The `train` flags a local rank is started with, besides the group's.
pub struct RankArgs<'a> {
    pub config: &'a std::path::Path,
    pub resume: bool,
    pub init_from: Option<&'a std::path::Path>,
}

/// `[train] devices = [...]` with two or more devices: this process trains as rank 0 on the
/// first and starts one `semboost train` child per other device as ranks 1.., all through a
/// coordinator on 127.0.0.1 (the processes of one machine, as `torchrun` starts them). The
/// children are killed if this process stops first.
#[derive(Debug, Default)]
pub struct DeviceRanks {
    /// The devices, rank order (empty: no local group).
    devices: Vec<semboost_model::DeviceKind>,
    children: Vec<(usize, std::process::Child)>,
}

impl DeviceRanks {
    /// Reads `[train] devices` (every entry checked, every device opened once) and, for two or
    /// more, points `args` at a local group of that many ranks with this process as rank 0.
    /// With `--nodes` the list is not used (each rank's device is its `--device`).
    pub fn plan(names: &[String], args: &mut DataParallelArgs) -> anyhow::Result<Self> {
        if names.is_empty() {
            return Ok(Self::default());
        }
        if args.nodes.is_some() {
            eprintln!("warning: [train] devices is not used with --nodes: each rank trains on its --device");
            return Ok(Self::default());
        }
        let devices = names
            .iter()
            .map(|name| {
                name.parse::<semboost_model::DeviceKind>()
                    .map_err(|e| anyhow::anyhow!("[train] devices: {name:?}: {e}"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        for kind in &devices {
            semboost_model::device(*kind).with_context(|| format!("[train] devices: {kind}"))?;
        }
        if devices.len() > 1 {
            let port = local_group_port(devices.len())?;
            args.nodes = Some(devices.len() as u32);
            args.node_rank = 0;
            args.coordinator = Some(format!("127.0.0.1:{port}"));
            args.node_host = Some("127.0.0.1".into());
            args.external_coordinator = false;
        }
        Ok(Self {
            devices,
            children: Vec::new(),
        })
    }

    /// The device this process trains on, when `[train] devices` names it.
    pub fn own_device(&self) -> Option<semboost_model::DeviceKind> {
        self.devices.first().copied()
    }

    /// Starts ranks 1.. as children: the same config and flags, each on its device, each with
    /// its own run directory `RUN_DIR/.rank-R` (they write no checkpoints; synthesised data
    /// is generated there).
    pub fn spawn(
        &mut self,
        rank_args: &RankArgs<'_>,
        dp: &DataParallelArgs,
        run_dir: &std::path::Path,
    ) -> anyhow::Result<()> {
        let exe = std::env::current_exe()
            .context("[train] devices: cannot find this program to start its ranks")?;
        let coordinator = dp.coordinator.clone().unwrap_or_default();
        for (rank, kind) in self.devices.iter().enumerate().skip(1) {
            let mut command = std::process::Command::new(&exe);
            command
                .args(["--device", &kind.to_string(), "train", "--quiet"])
                .arg("--config")
                .arg(rank_args.config)
                .arg("--out")
                .arg(run_dir.join(format!(".rank-{rank}")))
                .args(["--nodes", &self.devices.len().to_string()])
                .args(["--node-rank", &rank.to_string()])
                .args(["--coordinator", &coordinator, "--node-host", "127.0.0.1"])
                .args(["--collective-timeout", &dp.collective_timeout.to_string()])
                .stdout(std::process::Stdio::null());
            if rank_args.resume {
                command.arg("--resume");
            }
            if let Some(dir) = rank_args.init_from {
                command.arg("--init-from").arg(dir);
            }
            let child = command
                .spawn()
                .with_context(|| format!("[train] devices: cannot start rank {rank} on {kind}"))?;
            self.children.push((rank, child));
        }
        Ok(())
    }

    /// Waits for every child; one that failed is an error naming its rank and device.
    pub fn finish(mut self) -> anyhow::Result<()> {
        for (rank, mut child) in std::mem::take(&mut self.children) {
            let status = child
                .wait()
                .with_context(|| format!("waiting for rank {rank}"))?;
            if !status.success() {
                bail!(
                    "rank {rank} (device {}) stopped with {status}; its error is above",
                    self.devices[rank]
                );
            }
        }
        Ok(())
    }
}

/// The coordinator port of a local group of `ranks`, with every rank's data port (coordinator
/// + 1 + rank) free too.
#[cfg(feature = "collective")]
fn local_group_port(ranks: usize) -> anyhow::Result<u16> {
    semboost_collective::free_port_block(ranks as u16 + 1)
        .context("[train] devices: no free ports on this machine for the local group")
}

/// Without data-parallel training the group never forms (`plan` says so): any free port.
#[cfg(not(feature = "collective"))]
fn local_group_port(_ranks: usize) -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .context("[train] devices: no free port on 127.0.0.1 for the coordinator")?
        .port())
}

impl Drop for DeviceRanks {
    fn drop(&mut self) {
        for (_, child) in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}
