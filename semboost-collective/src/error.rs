//! Typed errors of the gradient all-reduce.

use std::time::Duration;

/// What went wrong joining, reducing or leaving a data-parallel group.
#[derive(Debug, thiserror::Error)]
pub enum CollectiveError {
    /// A setting is out of range or malformed.
    #[error("data-parallel setting `{setting}`: {problem}")]
    Config {
        /// The setting (flag or config key).
        setting: &'static str,
        /// What is wrong and what was expected.
        problem: String,
    },
    /// An operation got no answer within the timeout: another rank died, was never started, or
    /// the network between the machines is down.
    #[error(
        "data-parallel {operation} got no answer from the other ranks within {} s: a rank died or was not started, or the coordinator {coordinator} or a peer is unreachable",
        .waited.as_secs_f64()
    )]
    Timeout {
        /// What was being waited for.
        operation: String,
        /// The coordinator's address.
        coordinator: String,
        /// How long was waited.
        waited: Duration,
    },
    /// burn's collective reported an error (after a peer died, burn's connection threads stop
    /// and later calls report that the collective's server is gone).
    #[error("data-parallel {operation} failed in burn-collective ({detail}): a rank died or lost its connection, or the ranks disagree on the operation")]
    Collective {
        /// What was being done.
        operation: String,
        /// burn-collective's error.
        detail: String,
    },
    /// The coordinator's port is taken or cannot be bound.
    #[error("data-parallel coordinator: cannot listen on port {port}: {source}")]
    CoordinatorPort {
        /// The port.
        port: u16,
        /// Why.
        source: std::io::Error,
    },
    /// A thread or runtime could not be started.
    #[error("data-parallel {what}: {source}")]
    Io {
        /// What was being started.
        what: &'static str,
        /// Why it failed.
        source: std::io::Error,
    },
}
