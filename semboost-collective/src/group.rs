//! One rank's membership of a data-parallel group: joining through the coordinator, summing a
//! vector over all ranks, leaving.
//!
//! Every rank is one burn-collective *node* with one local peer (this process's training
//! device); the global all-reduce is burn's ring all-reduce over the nodes' data services.

use std::str::FromStr;
use std::time::Duration;

use burn_backend::ops::FloatTensorOps;
use burn_backend::TensorData;
use burn_collective::{
    all_reduce, finish_collective, register, reset_collective, AllReduceStrategy, CollectiveConfig,
    PeerId, ReduceOperation,
};
use burn_communication::Address;

use crate::bounded::bounded;
use crate::error::CollectiveError;

/// burn 0.21's CPU backend, which only carries the buffers (see `Cargo.toml`).
type Transport = burn_flex::Flex;

/// The one local peer of every node.
const LOCAL_PEER: u32 = 0;

/// Most ranks a group may have (a limit stated before anything is started).
pub const MAX_NODES: u32 = 1024;

/// Where a rank finds the others.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupConfig {
    /// Ranks in the group (processes, one per machine or per device), ≥ 2.
    pub nodes: u32,
    /// This process's rank, `0..nodes` (it picks the process's share of the data; burn's
    /// collective numbers its nodes itself).
    pub rank: u32,
    /// The coordinator's `HOST:PORT`, the same on every rank.
    pub coordinator: String,
    /// The host name or IP address by which the other ranks reach this one.
    pub node_host: String,
    /// The port of this rank's tensor data service (the peers download gradients from it).
    pub data_port: u16,
    /// Longest wait for the other ranks in any one operation.
    pub timeout: Duration,
}

impl GroupConfig {
    /// Checks every field before anything is started.
    pub fn validate(&self) -> Result<(), CollectiveError> {
        if !(2..=MAX_NODES).contains(&self.nodes) {
            return Err(config_error(
                "nodes",
                format!("{} ranks; expected 2 to {MAX_NODES}", self.nodes),
            ));
        }
        if self.rank >= self.nodes {
            return Err(config_error(
                "node rank",
                format!("{}; expected 0 to {}", self.rank, self.nodes - 1),
            ));
        }
        host_port(&self.coordinator).map_err(|p| config_error("coordinator", p))?;
        if self.node_host.is_empty() || self.node_host.contains(['/', ' ']) {
            return Err(config_error(
                "node host",
                format!("{:?}; expected a host name or IP address", self.node_host),
            ));
        }
        if self.data_port == 0 {
            return Err(config_error("data port", "0; expected 1 to 65535".into()));
        }
        if self.timeout.is_zero() {
            return Err(config_error("timeout", "0 s; expected > 0".into()));
        }
        Ok(())
    }

    fn collective_config(&self) -> Result<CollectiveConfig, CollectiveError> {
        let address =
            |setting, text: String| Address::from_str(&text).map_err(|e| config_error(setting, e));
        Ok(CollectiveConfig::default()
            .with_num_devices(1)
            .with_num_nodes(self.nodes)
            .with_global_address(address(
                "coordinator",
                format!("ws://{}", self.coordinator),
            )?)
            .with_node_address(address(
                "node host",
                format!("ws://{}:{}", self.node_host, self.data_port),
            )?)
            .with_data_service_port(self.data_port)
            .with_global_all_reduce_strategy(AllReduceStrategy::Ring))
    }
}

/// This process's place in a running group.
#[derive(Debug)]
pub struct Group {
    config: GroupConfig,
}

impl Group {
    /// Registers with the coordinator and waits (at most the timeout) until all ranks have.
    pub fn join(config: &GroupConfig) -> Result<Self, CollectiveError> {
        config.validate()?;
        crate::logging::quiet();
        let collective = config.collective_config()?;
        reset_collective::<Transport>();
        let device = burn_flex::FlexDevice;
        bounded(
            format!("join of {} ranks", config.nodes),
            &config.coordinator,
            config.timeout,
            move || register::<Transport>(PeerId::from(LOCAL_PEER), device, collective),
        )?;
        Ok(Self {
            config: config.clone(),
        })
    }

    /// Ranks in the group.
    pub fn nodes(&self) -> u32 {
        self.config.nodes
    }

    /// This process's rank.
    pub fn rank(&self) -> u32 {
        self.config.rank
    }

    /// The element-wise sum of every rank's `values` (all ranks must pass the same length),
    /// the same on every rank. `operation` names the call in errors ("all-reduce of step 7").
    pub fn all_reduce_sum(
        &self,
        values: Vec<f32>,
        operation: &str,
    ) -> Result<Vec<f32>, CollectiveError> {
        let len = values.len();
        // The ring splits the vector into one slice per rank: pad short vectors.
        let padded_len = len.max(self.config.nodes as usize);
        let mut padded = values;
        padded.resize(padded_len, 0.0);
        let device = burn_flex::FlexDevice;
        let summed = bounded(
            operation.to_string(),
            &self.config.coordinator,
            self.config.timeout,
            move || {
                let tensor =
                    Transport::float_from_data(TensorData::new(padded, [padded_len]), &device);
                all_reduce::<Transport>(PeerId::from(LOCAL_PEER), tensor, ReduceOperation::Sum)
            },
        )?;
        let data =
            futures::executor::block_on(Transport::float_into_data(summed)).map_err(|e| {
                CollectiveError::Collective {
                    operation: operation.to_string(),
                    detail: format!("reading the summed tensor: {e:?}"),
                }
            })?;
        let mut out = data
            .into_vec::<f32>()
            .map_err(|e| CollectiveError::Collective {
                operation: operation.to_string(),
                detail: format!("the summed tensor is not f32: {e:?}"),
            })?;
        out.truncate(len);
        Ok(out)
    }

    /// Tells the coordinator this rank is done (at most the timeout).
    pub fn leave(self) -> Result<(), CollectiveError> {
        bounded(
            "leave".to_string(),
            &self.config.coordinator,
            self.config.timeout,
            || finish_collective::<Transport>(PeerId::from(LOCAL_PEER)),
        )
    }
}

fn config_error(setting: &'static str, problem: String) -> CollectiveError {
    CollectiveError::Config { setting, problem }
}

/// Checks `HOST:PORT` (port 1–65535) and returns the port.
pub fn host_port(text: &str) -> Result<u16, String> {
    let (host, port) = text
        .rsplit_once(':')
        .ok_or_else(|| format!("{text:?}; expected HOST:PORT"))?;
    if host.is_empty() || host.contains(['/', ' ']) {
        return Err(format!(
            "{text:?}; expected HOST:PORT with a host name or IP"
        ));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => Ok(p),
        _ => Err(format!("{text:?}: port {port:?}; expected 1 to 65535")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> GroupConfig {
        GroupConfig {
            nodes: 2,
            rank: 1,
            coordinator: "127.0.0.1:29500".into(),
            node_host: "127.0.0.1".into(),
            data_port: 29501,
            timeout: Duration::from_secs(5),
        }
    }

    #[test]
    fn a_valid_config_passes() {
        config().validate().unwrap();
    }

    #[test]
    fn each_bad_setting_is_named() {
        let cases: [(fn(&mut GroupConfig), &str); 7] = [
            (|c| c.nodes = 1, "`nodes`"),
            (|c| c.rank = 2, "`node rank`"),
            (|c| c.coordinator = "localhost".into(), "`coordinator`"),
            (|c| c.coordinator = "localhost:0".into(), "`coordinator`"),
            (
                |c| c.coordinator = "localhost:99999".into(),
                "`coordinator`",
            ),
            (|c| c.data_port = 0, "`data port`"),
            (|c| c.timeout = Duration::ZERO, "`timeout`"),
        ];
        for (spoil, setting) in cases {
            let mut c = config();
            spoil(&mut c);
            let message = c.validate().unwrap_err().to_string();
            assert!(message.contains(setting), "{message} should name {setting}");
        }
    }

    #[test]
    fn host_port_reads_names_and_addresses() {
        assert_eq!(host_port("node-0.cluster:29500"), Ok(29500));
        assert_eq!(host_port("10.0.0.2:1"), Ok(1));
        assert!(host_port(":80").is_err());
    }
}
