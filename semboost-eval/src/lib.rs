//! # semboost-eval
//!
//! Evaluation of [SemanticBoost](https://arxiv.org/abs/2310.20323) (paper §4.1): the T2M
//! protocol's metrics ([`metrics`]), the T2M evaluator networks ([`evaluator`]) and the
//! status-similarity metrics TS/HOS/LFS ([`status_similarity`], paper Table 2), plus
//! evaluation on a dataset of our own ([`data`]: evaluator training and embedding) and the
//! Table 1 / Table 2 report of `semboost eval` ([`report`]), and the spatial-control
//! evaluation of `semboost eval-control` ([`control_suite`], issue #40).

pub mod control_suite;
pub mod data;
mod error;
pub mod evaluator;
pub mod metrics;
pub mod report;
pub mod status_similarity;

pub use error::EvalError;
