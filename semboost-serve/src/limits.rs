//! Bounds on a request, checked before any work starts (README "Serving a web page" lists them).
//! They keep one request from holding a model for minutes and the server's memory bounded.

/// Longest prompt, in characters (a HumanML3D caption is ~12 words; enhanced ones ~60).
pub const MAX_TEXT_CHARS: usize = 500;
/// Most frames of one motion (HumanML3D's 196 = 9.8 s); a model's own window may be shorter.
pub const MAX_FRAMES: usize = 196;
/// Most `|`-separated segments of one prompt (a DoubleTake long motion).
pub const MAX_SEGMENTS: usize = 8;
/// Most frames of a long motion, all segments together (60 s at 20 fps).
pub const MAX_LONG_FRAMES: usize = 1200;
/// Most samples of one request.
pub const MAX_SAMPLES: usize = 4;
/// Requests waiting or running per model; one more is refused with 503.
pub const MAX_QUEUE: usize = 32;
/// Finished jobs kept for download; the oldest finished one is forgotten beyond this.
pub const MAX_KEPT_JOBS: usize = 64;
/// Largest request body, in bytes: a full `control` of 196 frames × 22 joints written as JSON
/// numbers is ~100 KB (a prompt alone is under 1 KB).
pub const MAX_BODY_BYTES: usize = 256 * 1024;
/// Longest `?wait=` of a status poll, in seconds.
pub const MAX_WAIT_S: f64 = 30.0;

/// The sampling bounds and defaults are every door's ([`semboost_motion::limits`],
/// [`semboost_diffusion::sampling`]): a request samples as `semboost generate` does.
pub use semboost_diffusion::sampling::{DEFAULT_GUIDANCE, DEFAULT_SECONDS, DEFAULT_STEPS};
pub use semboost_motion::limits::{MAX_GUIDANCE, MAX_STEPS};

/// Longest wait for a request's headers, counted from the connection's start or the end of
/// its previous answer: a client that connects and sends nothing, or trickles its headers, is
/// disconnected after this (slowloris), and so is an idle keep-alive connection.
pub const HEADER_READ_TIMEOUT_S: u64 = 10;
/// Longest wait for a request's body once its headers arrived (then `408`).
pub const BODY_READ_TIMEOUT_S: u64 = 10;
/// Most connections open at once; one more is answered `503` and closed, so idle clients
/// cannot exhaust the server's file descriptors.
pub const MAX_CONNECTIONS: usize = 512;

/// The connection-level bounds, as [`crate::serve`] applies them (the defaults above; tests use
/// shorter ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConnectionLimits {
    /// See [`HEADER_READ_TIMEOUT_S`].
    pub header_read_timeout: std::time::Duration,
    /// See [`BODY_READ_TIMEOUT_S`].
    pub body_read_timeout: std::time::Duration,
    /// See [`MAX_CONNECTIONS`].
    pub max_connections: usize,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        Self {
            header_read_timeout: std::time::Duration::from_secs(HEADER_READ_TIMEOUT_S),
            body_read_timeout: std::time::Duration::from_secs(BODY_READ_TIMEOUT_S),
            max_connections: MAX_CONNECTIONS,
        }
    }
}
