//! The connection layer under the routes (issue #39): hyper's HTTP/1 server with the bounds
//! `axum::serve` does not offer — a header read timeout (a client that connects and sends
//! nothing, trickles its headers or idles between keep-alive requests is disconnected), a cap
//! on open connections (one more gets a `503` and is closed at once, so idle clients cannot use
//! up the process's file descriptors), and a graceful stop that lets answers in flight finish.
//! The body read timeout is the routes' ([`crate::api`]), where the body is read.

use std::sync::Arc;
use std::time::Duration;

use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Semaphore};
use tokio::task::JoinSet;

use crate::error::ServeError;
use crate::limits::ConnectionLimits;
use crate::{router, AppState};

/// How long a connection refused for the cap may take to receive its `503`.
const REFUSAL_WRITE_TIMEOUT: Duration = Duration::from_secs(2);
/// Pause after a failed `accept` (out of descriptors), instead of spinning on it.
const ACCEPT_BACKOFF: Duration = Duration::from_millis(50);
/// How long a stop waits for the answers in flight.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(10);

/// The answer to a connection beyond the cap.
const BUSY_RESPONSE: &str = "HTTP/1.1 503 Service Unavailable\r\n\
    Content-Type: application/json\r\nRetry-After: 5\r\nConnection: close\r\n\
    Content-Length: 77\r\n\r\n\
    {\"error\": \"too many open connections; retry in a few seconds\", \"field\": null}";

/// Serves `state` on `listener` until `shutdown` resolves, within `state`'s connection limits.
pub async fn serve(
    listener: TcpListener,
    state: AppState,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    let limits = state.connection_limits;
    let app = router(state);
    let permits = Arc::new(Semaphore::new(limits.max_connections));
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut connections = JoinSet::new();
    tokio::pin!(shutdown);
    loop {
        let stream = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => stream,
                Err(_) => {
                    tokio::time::sleep(ACCEPT_BACKOFF).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        while connections.try_join_next().is_some() {}
        match Arc::clone(&permits).try_acquire_owned() {
            Ok(permit) => {
                let service = TowerToHyperService::new(app.clone());
                let stop = stop_rx.clone();
                connections.spawn(async move {
                    serve_connection(stream, service, limits, stop).await;
                    drop(permit);
                });
            }
            Err(_) => {
                connections.spawn(refuse_busy(stream));
            }
        }
    }
    let _ = stop_tx.send(true);
    let drain = async { while connections.join_next().await.is_some() {} };
    let _ = tokio::time::timeout(SHUTDOWN_GRACE, drain).await;
    Ok(())
}

/// One connection: HTTP/1 with the header read timeout, stopped gracefully on `stop`.
async fn serve_connection(
    stream: TcpStream,
    service: TowerToHyperService<axum::Router>,
    limits: ConnectionLimits,
    mut stop: watch::Receiver<bool>,
) {
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout);
    let connection = builder.serve_connection(TokioIo::new(stream), service);
    tokio::pin!(connection);
    tokio::select! {
        _ = connection.as_mut() => {}
        _ = stop.changed() => {
            connection.as_mut().graceful_shutdown();
            let _ = connection.await;
        }
    }
}

/// Answers `503` to a connection beyond the cap and closes it.
async fn refuse_busy(mut stream: TcpStream) {
    let write = async {
        stream.write_all(BUSY_RESPONSE.as_bytes()).await?;
        stream.shutdown().await
    };
    let _ = tokio::time::timeout(REFUSAL_WRITE_TIMEOUT, write).await;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_busy_answer_declares_its_own_length() {
        let (head, body) = BUSY_RESPONSE.split_once("\r\n\r\n").unwrap();
        assert!(
            head.contains(&format!("Content-Length: {}", body.len())),
            "{}",
            body.len()
        );
        serde_json::from_str::<serde_json::Value>(body).unwrap();
    }
}
