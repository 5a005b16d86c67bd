//! # semboost-benches
//!
//! How fast semboost is: the criterion benches of every crate (`benches/`, `cargo bench -p
//! semboost-benches`) and the [headline] timings `semboost bench` runs and prints, with
//! `benches/reference/` timing the same networks in PyTorch (docs/performance.md).

mod error;
pub mod headline;

pub use error::{BenchError, Result};
