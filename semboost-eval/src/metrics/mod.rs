//! The T2M evaluation metrics (Guo et al. 2022, *Generating Diverse and Natural 3D Human
//! Motions from Text*, §5; the SemanticBoost paper's Table 1 uses the same protocol): FID,
//! R-precision, MM-Dist, Diversity, MultiModality and replication statistics, computed from
//! precomputed evaluator embeddings exactly as the reference `utils/metrics.py`; and the
//! spatial-control metrics of OmniControl ([`control_metrics`]).

mod control;
mod distance;
mod diversity;
mod embeddings;
mod error;
mod fid;
mod matching;
mod stats;
mod t2m;

pub use control::{
    control_metrics, mean_skating_ratio, skating_ratio, ControlMetrics, SKATING_HEIGHT_M,
    SKATING_SPEED_MPS, SKATING_WINDOW, TRAJECTORY_FAIL_M,
};
pub use distance::euclidean_distance_matrix;
pub use diversity::{diversity, multimodality, PairIndices, DIVERSITY_TIMES, MM_REPEATS, MM_TIMES};
pub use embeddings::{Embeddings, RepeatedEmbeddings};
pub use error::MetricsError;
pub use fid::{fid, frechet_distance, ActivationStatistics, FidResult, FID_EPS, SINGULAR_REL_TOL};
pub use matching::{matching_score, BatchMatching, MatchingResult, T2M_BATCH_SIZE, TOP_K};
pub use stats::{ReplicationStats, CONFIDENCE_Z};
pub use t2m::{evaluate_t2m, T2mInputs, T2mMetrics, T2mOptions};
