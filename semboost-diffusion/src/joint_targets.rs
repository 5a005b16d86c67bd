//! Joint targets imposed on x̂0 (issue #40): a joint's root-relative position (the RIC block of
//! the 263 / 269 features) set so that, with x̂0's own root, the joint lands on its target; and
//! the pelvis height set where a trajectory gives it.
//!
//! Why this and not OmniControl's gradient guidance: the RIC block *is* each joint's position
//! in the root's facing frame, so once the root is where it should be ([`crate::RootPath`],
//! imposed before this) the joint's target has a closed form, and imposing it on x̂0 at every
//! step is the same projection MDM's inpainting is — the model then moves the rest of the limb
//! (rotations, velocities, neighbouring joints) to agree on the next step, and the last step
//! meets the target exactly. Gradient guidance through the recovery reaches a target only
//! approximately and costs a backward pass per step.

use burn::tensor::Tensor;
use glam::DVec3;
use semboost_motion::control::{reach_targets, ControlTargets, Target};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::features::layout_263 as layout;
use semboost_motion::skeleton::JOINTS;

use crate::canonical_pose::PoseColumns;
use crate::constraint::{on_host, X0Constraint};
use crate::error::{DiffusionError, Result};

/// A target in the canonical frame: joint `joint` at `row`, at `position` (x, z relative to
/// the anchor's root when the targets are relative; y absolute, `None` = free).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTarget {
    pub row: usize,
    pub joint: usize,
    pub x: f64,
    pub y: Option<f64>,
    pub z: f64,
}

/// Joint targets on normalised samples of one motion.
#[derive(Clone, Debug)]
pub struct JointTargets {
    dims: [usize; 3],
    rows: usize,
    targets: Vec<JointTarget>,
    /// The frame whose root the targets' x/z are relative to (`None`: absolute).
    anchor: Option<usize>,
    columns: PoseColumns,
}

impl JointTargets {
    /// Targets for samples `dims = (1, window, F)` whose first `rows` rows are the motion.
    pub fn new(
        dims: [usize; 3],
        rows: usize,
        targets: Vec<JointTarget>,
        anchor: Option<usize>,
        stats: &FeatureStats,
    ) -> Result<Self> {
        let bad = targets.iter().any(|t| t.row >= rows || t.joint >= JOINTS)
            || anchor.is_some_and(|a| a >= rows);
        if dims[0] != 1 || rows > dims[1] || bad || stats.mean.len() < layout::RIC.end {
            return Err(DiffusionError::shape(
                "joint targets",
                format!("one motion of ≤ {} rows, targets inside it", dims[1]),
                &[dims[0], rows, targets.len()],
            ));
        }
        Ok(Self {
            dims,
            rows,
            targets,
            anchor,
            columns: PoseColumns::new(dims[2], stats),
        })
    }
}

impl X0Constraint for JointTargets {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn propagates(&self) -> bool {
        true
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        on_host(x0, |values| {
            let mut poses = self.columns.read(values, self.rows);
            let origin = self.anchor.map_or(DVec3::ZERO, |a| poses.position[a]);
            let targets = ControlTargets::from_fn(self.rows, |t, j| {
                self.targets
                    .iter()
                    .find(|k| k.row == t && k.joint == j)
                    .map(|k| Target {
                        x: (k.x + origin.x) as f32,
                        y: k.y.map(|y| y as f32),
                        z: (k.z + origin.z) as f32,
                    })
            });
            reach_targets(&mut poses.poses, &targets);
            self.columns.write(values, &poses);
        })
    }
}
