//! The group's coordinator: burn-collective's global orchestrator, a WebSocket server that
//! registers the ranks and tells each where the others' data services are. It carries no
//! gradients, so one small process (or a thread of rank 0) serves any number of ranks.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::CollectiveError;

/// Serves as the coordinator on `host:port` until the process gets Ctrl-C or SIGTERM: give
/// loopback for ranks on this machine, an interface's address (or `0.0.0.0`) for ranks on
/// others. Fails at once when the port cannot be bound.
pub fn run_coordinator(host: IpAddr, port: u16) -> Result<(), CollectiveError> {
    check_port_free(host, port)?;
    crate::logging::quiet();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|source| CollectiveError::Io {
            what: "coordinator runtime",
            source,
        })?;
    runtime.block_on(burn_collective::start_global_orchestrator_on(
        &host.to_string(),
        port,
    ));
    Ok(())
}

/// Longest a coordinator started by [`spawn_coordinator`] may take to accept connections (a
/// loaded machine starts the thread late; a port taken meanwhile never accepts).
pub const COORDINATOR_START_TIMEOUT: Duration = Duration::from_secs(30);

/// Starts the coordinator on a background thread of this process (rank 0 hosting it) and
/// returns once it accepts connections, retrying with a bounded back-off for at most
/// [`COORDINATOR_START_TIMEOUT`]: the port is checked first, and a port taken between that
/// check and the coordinator's own bind (another program, or a port handed out again) is an
/// error here rather than ranks retrying against nothing until their join times out.
pub fn spawn_coordinator(host: IpAddr, port: u16) -> Result<JoinHandle<()>, CollectiveError> {
    check_port_free(host, port)?;
    let handle = std::thread::Builder::new()
        .name("semboost-coordinator".into())
        .spawn(move || {
            if let Err(e) = run_coordinator(host, port) {
                eprintln!("error: {e}");
            }
        })
        .map_err(|source| CollectiveError::Io {
            what: "coordinator thread",
            source,
        })?;
    wait_until_listening(host, port, &handle)?;
    Ok(handle)
}

/// Polls `host:port` (loopback for `0.0.0.0`; 10 ms, doubling to 500 ms) until it accepts a
/// connection, the coordinator's thread ends (its bind failed) or the start timeout passes.
fn wait_until_listening(
    host: IpAddr,
    port: u16,
    handle: &JoinHandle<()>,
) -> Result<(), CollectiveError> {
    let reachable = if host.is_unspecified() {
        IpAddr::V4(Ipv4Addr::LOCALHOST)
    } else {
        host
    };
    let address = SocketAddr::from((reachable, port));
    let started = Instant::now();
    let mut pause = Duration::from_millis(10);
    loop {
        if TcpStream::connect_timeout(&address, Duration::from_secs(1)).is_ok() {
            return Ok(());
        }
        let gave_up = if handle.is_finished() {
            Some("the coordinator stopped before it listened (the port was taken after the check)")
        } else if started.elapsed() > COORDINATOR_START_TIMEOUT {
            Some("the coordinator did not listen within the start timeout")
        } else {
            None
        };
        if let Some(reason) = gave_up {
            return Err(CollectiveError::CoordinatorPort {
                port,
                source: std::io::Error::new(std::io::ErrorKind::AddrInUse, reason),
            });
        }
        std::thread::sleep(pause);
        pause = (pause * 2).min(Duration::from_millis(500));
    }
}

fn check_port_free(host: IpAddr, port: u16) -> Result<(), CollectiveError> {
    if port == 0 {
        return Err(CollectiveError::Config {
            setting: "coordinator",
            problem: "port 0; expected 1 to 65535".into(),
        });
    }
    TcpListener::bind((host, port))
        .map(drop)
        .map_err(|source| CollectiveError::CoordinatorPort { port, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_port_is_named() {
        let taken = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = taken.local_addr().unwrap().port();
        let message = spawn_coordinator(IpAddr::V4(Ipv4Addr::LOCALHOST), port)
            .unwrap_err()
            .to_string();
        assert!(message.contains(&format!("port {port}")), "{message}");
    }
}
