//! A realism step of spatial control (issue #40): the feet held where they touch down, imposed
//! on x̂0 at every denoising step after the root path ([`crate::RootPath`]).
//!
//! Why: a root moved onto a trajectory carries the feet with it, and the model, trained on
//! walks whose stride matches their speed, only partly re-strides in the steps that follow —
//! on the held-out suite the raw joints skated in 0.36 of the frames against 0.13 without
//! control. [`semboost_motion::cleanup::lock_feet`] (the foot lock of the cleanup: each foot
//! held while it is near its lowest height, the leg re-solved by two-bone IK, the pelvis left
//! where it is) applied to x̂0 shows the model planted feet under the imposed root, and it
//! builds the steps around them.

use burn::tensor::Tensor;
use semboost_motion::cleanup::{lock_feet, CleanupConfig};
use semboost_motion::dataset::FeatureStats;

use crate::canonical_pose::PoseColumns;
use crate::constraint::{on_host, X0Constraint};
use crate::error::{DiffusionError, Result};

/// The foot lock on normalised samples of one motion.
#[derive(Clone, Debug)]
pub struct FootLock {
    dims: [usize; 3],
    rows: usize,
    columns: PoseColumns,
    config: CleanupConfig,
}

impl FootLock {
    /// For samples `dims = (1, window, F)` whose first `rows` rows are the motion.
    pub fn new(
        dims: [usize; 3],
        rows: usize,
        stats: &FeatureStats,
        config: CleanupConfig,
    ) -> Result<Self> {
        if dims[0] != 1 || rows > dims[1] || stats.mean.len() != dims[2] {
            return Err(DiffusionError::shape(
                "foot lock",
                format!("one motion of ≤ {} rows", dims[1]),
                &[dims[0], rows, stats.mean.len()],
            ));
        }
        Ok(Self {
            dims,
            rows,
            columns: PoseColumns::new(dims[2], stats),
            config,
        })
    }
}

impl X0Constraint for FootLock {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn propagates(&self) -> bool {
        true
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        on_host(x0, |values| {
            let mut poses = self.columns.read(values, self.rows);
            lock_feet(&mut poses.poses, &self.config);
            self.columns.write(values, &poses);
        })
    }
}
