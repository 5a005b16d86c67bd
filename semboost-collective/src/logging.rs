//! burn-communication (0.21) installs a global tracing subscriber at INFO level on stdout the
//! first time it starts a server, unless one is set already: every gradient download of every
//! step would print a line into a training run's output. [`quiet`] sets one first that passes
//! warnings and errors to stderr, where the rest of a command's diagnostics go.

use tracing_core::LevelFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::Layer;

/// Sets the WARN-level stderr subscriber unless the program set its own.
pub(crate) fn quiet() {
    let layer = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_filter(LevelFilter::WARN);
    // Fails only when a subscriber is set already (the program's own, or an earlier call).
    let _ = tracing_subscriber::registry().with(layer).try_init();
}
