//! Data-parallel training over several processes, on one machine or many: every step, each
//! process (a *rank*) computes the gradients of its share of the global batch, and this crate
//! sums them over all ranks through burn's collective in its global mode (issue #21), so every
//! rank applies the same update and the ranks' weights stay equal.
//!
//! The pieces are burn-collective's: a global *coordinator* (its orchestrator, a WebSocket
//! server that introduces the nodes to each other, [`run_coordinator`] / [`spawn_coordinator`]),
//! and on every rank a *node* ([`Group::join`]) with a peer-to-peer tensor data service on its
//! own port, over which the ring all-reduce moves the gradients. Only coordination goes through
//! the coordinator.
//!
//! What this crate adds is what a training loop needs around it: a plain `Vec<f32>` interface
//! (the version split is explained in `Cargo.toml`), validated addresses and ports, and a bound
//! on every wait ([`GroupConfig::timeout`]): a rank that died or a network that broke makes the
//! other ranks fail with [`CollectiveError::Timeout`] (or burn's own error) instead of hanging.

mod bounded;
mod coordinator;
mod error;
mod group;
mod logging;
mod ports;

pub use coordinator::{run_coordinator, spawn_coordinator};
pub use error::CollectiveError;
pub use group::{host_port, Group, GroupConfig, MAX_NODES};
pub use ports::free_port_block;
