//! Root-path projection: the smallest change to x̂0's root velocities that makes its integrated
//! root pass exactly through given headings and ground positions.
//!
//! Why: the 263/269 features carry the root as velocities (HumanML3D's `recover_root_rot_pos`
//! integrates row t's rotation and ground velocity into frame t + 1), so inpainting the kept
//! frames of an edit keeps their *increments* but not *where* they are — a regenerated middle
//! that walks 30 cm further moves every later kept frame by 30 cm (issue #40 measured 1.44 m).
//! And a trajectory is a list of places, which no feature column holds. Projecting onto the
//! places at every denoising step (as GMD's trajectory imputation does, in the integrated
//! rather than the velocity domain) lets the model adapt the body to the corrected root on the
//! next step, and the last step's x̂0 meets every target to float round-off.
//!
//! The joints' local velocities move with the root (a rigid shift of the body's path), so the
//! features stay consistent: left as the model made them, a planted foot's zero velocity says
//! it stays while the corrected root carries it away, and the model keeps the stride it had
//! (on the held-out suite, raw-joint foot skating went from 0.46 to 0.36 of the frames).
//!
//! Between two consecutive targets the residual is spread evenly over the free rows between them
//! — the least-squares smallest change of those rows' velocities (in the world frame for
//! positions; rotations preserve length) that closes it. Headings first (positions depend on
//! them), each target in order, so earlier targets stay met.

use burn::tensor::Tensor;
use glam::{DQuat, DVec3};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::features::layout_263 as layout;

use crate::constraint::{on_host, X0Constraint};
use crate::error::{DiffusionError, Result};

/// Where the root should be, per motion frame `0..=rows` (frame `rows` is the one the last row's
/// velocity reaches: a joints clip of T frames has T − 1 feature rows). Canonical frame of the
/// features: frame 0 at the origin with heading 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RootTargets {
    /// Heading, as `recover_root_rot_pos` integrates the rotation velocities (the half angle of
    /// the root's turn about Y, radians).
    pub heading: Vec<Option<f64>>,
    /// Ground position (x, z), metres.
    pub position: Vec<Option<[f64; 2]>>,
    /// The first position target is where the sample already is and later ones are taken
    /// relative to it (a trajectory whose placement in the world is decided afterwards).
    pub relative: bool,
}

impl RootTargets {
    /// No targets for `frames` frames.
    pub fn none(frames: usize) -> Self {
        Self {
            heading: vec![None; frames],
            position: vec![None; frames],
            relative: false,
        }
    }

    /// Whether any target is set.
    pub fn is_empty(&self) -> bool {
        self.heading.iter().all(Option::is_none) && self.position.iter().all(Option::is_none)
    }
}

/// Root velocities of one motion (rotation velocity, ground velocity x, z per row).
pub type RootVelocities = Vec<[f64; 3]>;

/// Integrated headings and positions of `vel` for frames `0..=rows`.
pub fn integrate(vel: &[[f64; 3]]) -> (Vec<f64>, Vec<DVec3>) {
    let mut heading = Vec::with_capacity(vel.len() + 1);
    let mut position = Vec::with_capacity(vel.len() + 1);
    let (mut a, mut p) = (0.0f64, DVec3::ZERO);
    heading.push(a);
    position.push(p);
    for v in vel {
        a += v[0];
        p += facing(a).inverse() * DVec3::new(v[1], 0.0, v[2]);
        heading.push(a);
        position.push(p);
    }
    (heading, position)
}

/// The root quaternion of heading `a`, as the reference builds it (`[cos a, 0, sin a, 0]`).
pub fn facing(a: f64) -> DQuat {
    DQuat::from_xyzw(0.0, a.sin(), 0.0, a.cos())
}

/// Corrects the free rows of `vel` (rows with `free[r]`) so that every target holds (those
/// with no free row before them since the previous target are left as they are).
pub fn project(vel: &mut [[f64; 3]], free: &[bool], targets: &RootTargets) {
    for k in targeted(&targets.heading) {
        let Some(prev) = previous(&targets.heading, k) else {
            continue;
        };
        let rows = free_rows(free, prev..k);
        if rows.is_empty() {
            continue;
        }
        let (heading, _) = integrate(vel);
        let step = (targets.heading[k].unwrap_or(0.0) - heading[k]) / rows.len() as f64;
        for r in rows {
            vel[r][0] += step;
        }
    }
    let mut offset = None;
    for k in targeted(&targets.position) {
        let (heading, position) = integrate(vel);
        let [x, z] = targets.position[k].unwrap_or_default();
        let goal = DVec3::new(x, 0.0, z);
        if targets.relative && offset.is_none() {
            offset = Some(position[k] - goal);
            continue;
        }
        let Some(prev) = previous(&targets.position, k) else {
            continue;
        };
        let rows = free_rows(free, prev..k);
        if rows.is_empty() {
            continue;
        }
        let residual = goal + offset.unwrap_or(DVec3::ZERO) - position[k];
        let step = DVec3::new(residual.x, 0.0, residual.z) / rows.len() as f64;
        for r in rows {
            let local = facing(heading[r + 1]) * step;
            vel[r][1] += local.x;
            vel[r][2] += local.z;
        }
    }
}

fn targeted<T>(targets: &[Option<T>]) -> Vec<usize> {
    (0..targets.len())
        .filter(|&k| targets[k].is_some())
        .collect()
}

/// The target before frame `k`: frame 0 (always at heading 0 and the origin) when none is set
/// before it; `None` for frame 0 itself.
fn previous<T>(targets: &[Option<T>], k: usize) -> Option<usize> {
    (k > 0).then(|| (0..k).rev().find(|&j| targets[j].is_some()).unwrap_or(0))
}

fn free_rows(free: &[bool], rows: std::ops::Range<usize>) -> Vec<usize> {
    rows.filter(|&r| free.get(r).copied().unwrap_or(false))
        .collect()
}

/// A root-path projection on normalised samples of one motion.
#[derive(Clone, Debug)]
pub struct RootPath {
    dims: [usize; 3],
    rows: usize,
    free: Vec<bool>,
    targets: RootTargets,
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl RootPath {
    /// A projection for samples `dims = (1, window, F)` whose first `free.len()` rows are the
    /// motion (`targets` for frames `0..=rows`), normalised with `stats`.
    pub fn new(
        dims: [usize; 3],
        free: Vec<bool>,
        targets: RootTargets,
        stats: &FeatureStats,
    ) -> Result<Self> {
        let rows = free.len();
        let frames_ok =
            targets.heading.len() == targets.position.len() && targets.heading.len() <= rows + 1;
        if dims[0] != 1 || rows > dims[1] || !frames_ok || stats.mean.len() != dims[2] {
            return Err(DiffusionError::shape(
                "root path",
                format!(
                    "one motion of ≤ {} rows with targets for ≤ rows + 1 frames",
                    dims[1]
                ),
                &[dims[0], rows, targets.heading.len(), targets.position.len()],
            ));
        }
        Ok(Self {
            dims,
            rows,
            free,
            targets,
            mean: stats.mean.clone(),
            std: stats.std.clone(),
        })
    }
}

impl X0Constraint for RootPath {
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn propagates(&self) -> bool {
        true
    }

    fn impose(&self, x0: Tensor<3>) -> Result<Tensor<3>> {
        let width = self.dims[2];
        on_host(x0, |values| {
            let (mean, std) = (&self.mean, &self.std);
            let mut vel: RootVelocities = (0..self.rows)
                .map(|r| std::array::from_fn(|c| (values[r * width + c] * std[c] + mean[c]) as f64))
                .collect();
            let before = vel.clone();
            project(&mut vel, &self.free, &self.targets);
            for (r, v) in vel.iter().enumerate() {
                for c in 0..3 {
                    values[r * width + c] = (v[c] as f32 - mean[c]) / std[c];
                }
            }
            self.move_joints_with_root(values, width, &before, &vel);
        })
    }
}

impl RootPath {
    /// Every joint's local velocity moved by the root's change (a rigid shift of the body's
    /// path), so the features stay consistent: a foot that slid with the old root still has
    /// the velocity of the new one.
    fn move_joints_with_root(
        &self,
        values: &mut [f32],
        width: usize,
        before: &[[f64; 3]],
        after: &[[f64; 3]],
    ) {
        let (heading, _) = integrate(after);
        let start = match width {
            semboost_motion::features::FEATURE_DIM_269 => {
                semboost_motion::features::layout_269::LOCAL_VEL.start
            }
            _ => layout::LOCAL_VEL.start,
        };
        for r in 0..self.rows {
            let d = DVec3::new(after[r][1] - before[r][1], 0.0, after[r][2] - before[r][2]);
            if d == DVec3::ZERO {
                continue;
            }
            let world = facing(heading[r + 1]).inverse() * d;
            let local = facing(heading[r]) * world;
            for j in 0..semboost_motion::skeleton::JOINTS {
                for (i, v) in [(0, local.x), (2, local.z)] {
                    let c = start + 3 * j + i;
                    let k = r * width + c;
                    let raw = values[k] * self.std[c] + self.mean[c] + v as f32;
                    values[k] = (raw - self.mean[c]) / self.std[c];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(rows: usize) -> RootVelocities {
        (0..rows)
            .map(|r| [0.01 * (r % 3) as f64, 0.002, 0.05])
            .collect()
    }

    #[test]
    fn targets_hold_after_projection_and_kept_rows_do_not_move() {
        let mut vel = walk(40);
        let before = vel.clone();
        let mut free = vec![true; 40];
        free[..10].fill(false);
        let mut targets = RootTargets::none(41);
        targets.heading[25] = Some(0.7);
        targets.position[25] = Some([1.0, -0.5]);
        targets.position[40] = Some([0.0, 2.0]);
        project(&mut vel, &free, &targets);
        let (heading, position) = integrate(&vel);
        assert!((heading[25] - 0.7).abs() < 1e-12);
        assert!((position[25] - DVec3::new(1.0, 0.0, -0.5)).length() < 1e-12);
        assert!((position[40] - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-12);
        assert_eq!(vel[..10], before[..10]);
    }

    #[test]
    fn relative_targets_keep_the_first_one_where_it_is() {
        let mut vel = walk(30);
        let (_, start) = integrate(&vel);
        let mut targets = RootTargets::none(31);
        targets.relative = true;
        targets.position[5] = Some([3.0, 3.0]);
        targets.position[30] = Some([4.0, 3.0]);
        project(&mut vel, &[true; 30], &targets);
        let (_, position) = integrate(&vel);
        assert!((position[5] - start[5]).length() < 1e-12);
        assert!((position[30] - position[5] - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn the_correction_is_spread_evenly_over_the_free_rows() {
        let mut vel = vec![[0.0; 3]; 10];
        let mut targets = RootTargets::none(11);
        targets.position[10] = Some([0.0, 1.0]);
        project(&mut vel, &[true; 10], &targets);
        assert!(vel
            .iter()
            .all(|v| (v[2] - 0.1).abs() < 1e-12 && v[1].abs() < 1e-12));
    }
}
