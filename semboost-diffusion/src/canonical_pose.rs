//! The joints of normalised feature rows in the canonical frame and back, for projections that
//! work on positions (joint targets, the foot lock): root from the integrated velocities and the
//! height column, the other joints from the RIC block (HumanML3D's `recover_from_ric`), and the
//! inverse that writes a moved pose into the same columns (the root's x/z stay the velocities').

use glam::{DVec3, Vec3};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::features::layout_263 as layout;
use semboost_motion::skeleton::JOINTS;

use crate::root_path::{facing, integrate};

/// Normalisation of the columns a pose reads and writes.
#[derive(Clone, Debug)]
pub(crate) struct PoseColumns {
    pub width: usize,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

/// The poses of rows `0..rows` with the headings they were read under.
pub(crate) struct Poses {
    pub poses: Vec<[Vec3; JOINTS]>,
    pub heading: Vec<f64>,
    pub position: Vec<DVec3>,
}

impl PoseColumns {
    /// Rows `width` wide, normalised with `stats`.
    pub fn new(width: usize, stats: &FeatureStats) -> Self {
        Self {
            width,
            mean: stats.mean.clone(),
            std: stats.std.clone(),
        }
    }

    fn denorm(&self, values: &[f32], at: usize) -> f64 {
        let c = at % self.width;
        (values[at] * self.std[c] + self.mean[c]) as f64
    }

    fn set(&self, values: &mut [f32], at: usize, v: f64) {
        let c = at % self.width;
        values[at] = (v as f32 - self.mean[c]) / self.std[c];
    }

    /// Rows `0..rows` of `values` (one motion, row-major) as canonical poses.
    pub fn read(&self, values: &[f32], rows: usize) -> Poses {
        let velocities: Vec<[f64; 3]> = (0..rows)
            .map(|r| std::array::from_fn(|c| self.denorm(values, r * self.width + c)))
            .collect();
        let (heading, position) = integrate(&velocities);
        let poses = (0..rows)
            .map(|r| self.pose(values, r, heading[r], position[r]))
            .collect();
        Poses {
            poses,
            heading,
            position,
        }
    }

    fn pose(&self, values: &[f32], r: usize, heading: f64, root: DVec3) -> [Vec3; JOINTS] {
        let row = r * self.width;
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

    /// Writes `poses` back (root height and RIC block of every row).
    pub fn write(&self, values: &mut [f32], poses: &Poses) {
        for (r, pose) in poses.poses.iter().enumerate() {
            let row = r * self.width;
            let turn = facing(poses.heading[r]);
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
}
