//! The group's coordinator: burn-collective's global orchestrator, a WebSocket server that
//! registers the ranks and tells each where the others' data services are. It carries no
//! gradients, so one small process (or a thread of rank 0) serves any number of ranks.

use std::net::TcpListener;
use std::thread::JoinHandle;

use crate::error::CollectiveError;

/// Serves as the coordinator on `port` (all interfaces) until the process gets Ctrl-C or
/// SIGTERM. Fails at once when the port cannot be bound.
pub fn run_coordinator(port: u16) -> Result<(), CollectiveError> {
    check_port_free(port)?;
    crate::logging::quiet();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|source| CollectiveError::Io {
            what: "coordinator runtime",
            source,
        })?;
    runtime.block_on(burn_collective::start_global_orchestrator(port));
    Ok(())
}

/// Starts the coordinator on a background thread of this process (rank 0 hosting it); the
/// port is checked first, so a taken port is an error here rather than a silent thread exit.
pub fn spawn_coordinator(port: u16) -> Result<JoinHandle<()>, CollectiveError> {
    check_port_free(port)?;
    std::thread::Builder::new()
        .name("semboost-coordinator".into())
        .spawn(move || {
            if let Err(e) = run_coordinator(port) {
                eprintln!("error: {e}");
            }
        })
        .map_err(|source| CollectiveError::Io {
            what: "coordinator thread",
            source,
        })
}

fn check_port_free(port: u16) -> Result<(), CollectiveError> {
    if port == 0 {
        return Err(CollectiveError::Config {
            setting: "coordinator",
            problem: "port 0; expected 1 to 65535".into(),
        });
    }
    TcpListener::bind(("0.0.0.0", port))
        .map(drop)
        .map_err(|source| CollectiveError::CoordinatorPort { port, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_port_is_named() {
        let taken = TcpListener::bind("0.0.0.0:0").unwrap();
        let port = taken.local_addr().unwrap().port();
        let message = spawn_coordinator(port).unwrap_err().to_string();
        assert!(message.contains(&format!("port {port}")), "{message}");
    }
}
