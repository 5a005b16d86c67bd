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

use burn::tensor::{Tensor, TensorData};
use glam::{DVec3, Vec3};
use semboost_motion::control::{reach_targets, ControlTargets, Target};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::features::layout_263 as layout;
use semboost_motion::skeleton::JOINTS;

use crate::constraint::X0Constraint;
use crate::error::{DiffusionError, Result};
use crate::host::read_back;
use crate::root_path::{facing, integrate};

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
    mean: Vec<f32>,
    std: Vec<f32>,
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
            mean: stats.mean.clone(),
            std: stats.std.clone(),
        })
    }

    fn denorm(&self, values: &[f32], at: usize) -> f64 {
        let c = at % self.dims[2];
        (values[at] * self.std[c] + self.mean[c]) as f64
    }

    fn set(&self, values: &mut [f32], at: usize, v: f64) {
        let c = at % self.dims[2];
        values[at] = (v as f32 - self.mean[c]) / self.std[c];
    }
}

impl X0Constraint for JointTargets {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        let device = x0.device();
        let dims = x0.dims();
        let mut values = read_back(x0)?;
        let velocities: Vec<[f64; 3]> = (0..self.rows)
            .map(|r| std::array::from_fn(|c| self.denorm(&values, r * dims[2] + c)))
            .collect();
        let (heading, position) = integrate(&velocities);
        let origin = self.anchor.map_or(DVec3::ZERO, |a| position[a]);
        let mut poses: Vec<[Vec3; JOINTS]> = (0..self.rows)
            .map(|r| self.pose(&values, r, heading[r], position[r]))
            .collect();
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
        reach_targets(&mut poses, &targets);
        for (r, pose) in poses.iter().enumerate() {
            self.write_pose(&mut values, r, heading[r], pose);
        }
        Ok(Tensor::from_data(TensorData::new(values, dims), &device))
    }
}

impl JointTargets {
    /// Row `r`'s joints in the canonical frame (recover_from_ric's rule, the root height from
    /// its column).
    fn pose(&self, values: &[f32], r: usize, heading: f64, root: DVec3) -> [Vec3; JOINTS] {
        let row = r * self.dims[2];
        let back = facing(heading).inverse();
        let ground = DVec3::new(root.x, 0.0, root.z);
        std::array::from_fn(|j| {
            if j == 0 {
                let y = self.denorm(values, row + layout::ROOT_Y.start);
                return DVec3::new(root.x, y, root.z).as_vec3();
            }
            let k = row + layout::RIC.start + 3 * (j - 1);
            let local = DVec3::new(
                self.denorm(values, k),
                self.denorm(values, k + 1),
                self.denorm(values, k + 2),
            );
            (back * local + ground).as_vec3()
        })
    }

    /// Writes `pose` back into row `r` (root height and RIC block; the root's x/z stay the
    /// root path's).
    fn write_pose(&self, values: &mut [f32], r: usize, heading: f64, pose: &[Vec3; JOINTS]) {
        let row = r * self.dims[2];
        let turn = facing(heading);
        let root = pose[0].as_dvec3();
        self.set(values, row + layout::ROOT_Y.start, root.y);
        for (j, p) in pose.iter().enumerate().skip(1) {
            let local = turn * (p.as_dvec3() - DVec3::new(root.x, 0.0, root.z));
            let k = row + layout::RIC.start + 3 * (j - 1);
            for (i, v) in [local.x, local.y, local.z].into_iter().enumerate() {
                self.set(values, k + i, v);
            }
        }
    }
}
