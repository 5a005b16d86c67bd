//! The web page, one self-contained HTML file with its script and a small `<canvas>` 3D viewer
//! of our own, embedded in the binary: nothing is fetched from the network at run time (README
//! "Serving a web page" says why no 3D library).
//!
//! URL parameters, for links and the browser test: `prompt`, `seconds`, `steps`, `guidance`,
//! `seed`, `samples`, `checkpoints` (comma-separated), `autostart=1` (submit at once),
//! `frame=N` (show frame N, paused), `embed=1` (only the 3D view of the first result).

/// The page served at `/`.
pub const INDEX_HTML: &str = include_str!("page.html");
