//! `semboost serve` (issue #20): a local web page and a JSON API for text-to-motion.
//!
//! People judge a text-to-motion model by watching it move, so this crate serves a page where a
//! prompt is typed, every loaded checkpoint can be compared side by side, each result plays in a
//! small 3D viewer and can be downloaded (joints `.npy`, BVH, GIF). Scripts use the same JSON API.
//!
//! - [`limits`]: every bound on a request (text, frames, samples, steps, queue), checked before
//!   any work starts.
//! - [`request`]: parsing and validation of `POST /api/generate`.
//! - [`queue`]: one worker thread per model runs one sampling job at a time; the others wait in
//!   FIFO order and can see their place. Jobs live in the server, not in a connection, so a client
//!   that disconnects loses nothing for anyone else.
//! - [`formats`]: the downloads: joints JSON for the viewer, and `.npy`, BVH and GIF from
//!   `semboost-render`'s exporter, the one `semboost generate` writes with.
//! - [`api`]: the axum routes; [`page`]: the embedded HTML+JS page (no network at run time).
//! - [`server`]: the connections: header and body read timeouts, a cap on open connections.

pub mod api;
pub mod error;
pub mod formats;
pub mod limits;
pub mod model;
pub mod page;
pub mod queue;
pub mod request;
pub mod server;

use std::net::SocketAddr;
use std::sync::Arc;

pub use api::router;
pub use error::{ApiError, ServeError};
pub use model::{MotionModel, NamedModel};
pub use queue::Jobs;
pub use server::serve;

/// Everything the routes share: the job table, and the connection limits.
#[derive(Clone)]
pub struct AppState {
    /// Jobs of every model, and the workers that run them.
    pub jobs: Arc<Jobs>,
    /// Timeouts and the connection cap ([`limits::ConnectionLimits::default`] unless set).
    pub connection_limits: limits::ConnectionLimits,
}

impl AppState {
    /// Starts one worker thread per model. Names must be unique and URL-safe.
    pub fn new(models: Vec<NamedModel>) -> Result<Self, ServeError> {
        Ok(Self {
            jobs: Arc::new(Jobs::start(models)?),
            connection_limits: limits::ConnectionLimits::default(),
        })
    }

    /// The same state with other connection limits.
    pub fn with_connection_limits(self, connection_limits: limits::ConnectionLimits) -> Self {
        Self {
            connection_limits,
            ..self
        }
    }
}

/// Binds `addr`, hands the bound address to `on_ready` (the port is known only then when 0 was
/// asked for) and serves until Ctrl-C, on a tokio runtime of its own (for callers that are not
/// async, like the CLI).
pub fn run(
    addr: SocketAddr,
    state: AppState,
    on_ready: impl FnOnce(SocketAddr),
) -> Result<(), ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(ServeError::Io)?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|source| ServeError::Bind { addr, source })?;
        on_ready(listener.local_addr().map_err(ServeError::Io)?);
        let ctrl_c = async {
            // An error here means no signal handler could be installed: serve until killed.
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        };
        serve(listener, state, ctrl_c).await
    })
}
