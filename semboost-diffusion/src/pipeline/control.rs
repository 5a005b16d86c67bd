//! [`LoadedModel::generate_controlled`]: text → motion with spatial control (issue #40): a
//! pelvis trajectory (dense or sparse waypoints) and joint targets in the world, OmniControl's
//! task.
//!
//! Method, chosen by measurement (docs/control.md): at every denoising step x̂0's root
//! velocities are projected onto the trajectory ([`RootPath`], the smallest change that meets
//! every waypoint, the joints' velocities moved with it), the feet are locked where they touch
//! down ([`FootLock`], a realism step), and each targeted joint's root-relative position and the
//! pelvis height are set on their targets ([`JointTargets`], two-bone IK for wrists and
//! ankles); the DDIM update keeps the model's own noise estimate so the projections reach
//! x_{t−1} ([`X0Constraint::propagates`]), the model adapts the rest of the body on the next
//! step, and the last step meets every target. The motion is generated in the
//! canonical frame with +Z turned towards the trajectory's first leg (the model walks forward
//! best) and placed so that its first waypoint is where the trajectory says; with joint targets
//! only, the canonical frame is the world (the motion starts at the origin facing +Z, as in
//! OmniControl).
//!
//! The foot-contact cleanup runs without its planted-feet shift (which moves the body off the
//! trajectory), with the feet locked after the targets are put back ([`clean_up_controlled`]).
//! Without the cleanup (`LoadedModel::cleanup = None`) the targets still hold: the last
//! denoising step met them in the features.

use std::ops::ControlFlow;

use glam::{DQuat, DVec3, Vec3};
use semboost_model::text::validate_captions;
use semboost_motion::cleanup::CleanupConfig;
use semboost_motion::control::{reach_targets, ControlErrors, ControlTargets};
use semboost_motion::features::{recover_from_ric_f64, Features, WorldFrame};
use semboost_motion::skeleton::{joint, JOINTS};

use super::{GeneratedMotion, LoadedModel};
use crate::constraint::{Constraints, X0Constraint};
use crate::edit::edit_sample;
use crate::error::{DiffusionError, Result};
use crate::foot_lock::FootLock;
use crate::inpaint::KeepMask;
use crate::joint_targets::{JointTarget, JointTargets};
use crate::root_path::{RootPath, RootTargets};
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

/// Shortest first leg (m) that sets the motion's heading; closer waypoints leave it at +Z.
pub const HEADING_LEG_M: f64 = 0.3;

/// A controlled motion and how closely it met its targets.
#[derive(Clone, Debug)]
pub struct ControlledMotion {
    /// Features (canonical) and joints (the targets' world).
    pub motion: GeneratedMotion,
    /// Distances between the targets and the joints written.
    pub errors: ControlErrors,
}

impl LoadedModel {
    /// One motion of `targets.frames()` frames from `text` that meets `targets` (module docs).
    /// Unreachable targets and lengths outside the window are errors before any sampling.
    ///
    /// # Shapes
    /// - `targets`: T frames, T ≤ the window → T joint frames
    pub fn generate_controlled(
        &self,
        text: &str,
        targets: &ControlTargets,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<ControlledMotion> {
        validate_captions(&[text]).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        let frames = targets.frames();
        let window = self.max_frames();
        if frames == 0 || frames > window {
            return Err(DiffusionError::input(format!(
                "the targets span {frames} frames; this checkpoint generates 1..={window}"
            )));
        }
        targets
            .check_reachable()
            .map_err(|e| DiffusionError::input(e.to_string()))?;
        let placement = Placement::of(targets);
        let dims = [1, window, self.stats.mean.len()];
        let root_path = RootPath::new(
            dims,
            vec![true; frames],
            placement.root_targets(targets),
            &self.stats,
        )?;
        let joint_targets = JointTargets::new(
            dims,
            frames,
            placement.joint_targets(targets),
            placement.anchor,
            &self.stats,
        )?;
        let foot_lock = FootLock::new(dims, frames, &self.stats, CleanupConfig::default())?;
        let constraints =
            Constraints::new([&root_path as &dyn X0Constraint, &foot_lock, &joint_targets])?;
        let schedule = self.config.diffusion.build()?;
        let sampler = Sampler::new(&schedule, sampler.clone())?;
        let condition = self.encode_texts(&[text])?;
        let rows = edit_sample(
            &self.model,
            &sampler,
            &condition,
            &vec![0.0; frames * dims[2]],
            &KeepMask::none(frames, dims[2]),
            Some(&constraints),
            progress,
        )?;
        let features = self.denormalized(text, rows)?;
        let mut joints = placement.place(&features, targets);
        self.check_in_box(text, &joints)?;
        if let Some(config) = &self.cleanup {
            clean_up_controlled(&mut joints, targets, config);
        }
        let errors = targets.errors(&joints);
        Ok(ControlledMotion {
            motion: GeneratedMotion {
                text: text.to_string(),
                features,
                joints,
            },
            errors,
        })
    }
}

/// The foot-contact cleanup of a controlled motion: smoothing, bone lengths and floor without
/// the planted-feet shift (it moves the pelvis off its trajectory), the targets put back (the
/// smoothing moves them by millimetres), then the feet locked under the placed pelvis and the
/// targets put back once more (a targeted foot may have been locked).
fn clean_up_controlled(
    joints: &mut [[Vec3; JOINTS]],
    targets: &ControlTargets,
    config: &CleanupConfig,
) {
    let first = CleanupConfig {
        pin_feet: false,
        lock_feet: false,
        ..config.clone()
    };
    semboost_motion::cleanup::clean_up(joints, &first);
    reach_targets(joints, targets);
    if config.lock_feet {
        semboost_motion::cleanup::lock_feet(joints, config);
        reach_targets(joints, targets);
    }
}

/// World ⇄ canonical for one set of targets: canonical +Z turned to the first leg's heading
/// (`yaw`), the first pelvis target (`anchor`) where the world has it.
struct Placement {
    anchor: Option<usize>,
    yaw: f64,
}

impl Placement {
    fn of(targets: &ControlTargets) -> Self {
        let pelvis: Vec<(usize, DVec3)> = (0..targets.frames())
            .filter_map(|t| {
                targets
                    .get(t, joint::PELVIS)
                    .map(|p| (t, DVec3::new(p.x as f64, 0.0, p.z as f64)))
            })
            .collect();
        let anchor = pelvis.first().copied();
        let leg = anchor.and_then(|(_, a)| {
            pelvis
                .iter()
                .map(|(_, p)| *p - a)
                .find(|d| d.length() >= HEADING_LEG_M)
        });
        Self {
            anchor: anchor.map(|(t, _)| t),
            yaw: leg.map_or(0.0, |d| d.x.atan2(d.z)),
        }
    }

    /// World → canonical rotation.
    fn to_canonical(&self) -> DQuat {
        DQuat::from_rotation_y(-self.yaw)
    }

    /// The anchor's world point (x, 0, z), or the origin.
    fn anchor_point(&self, targets: &ControlTargets) -> DVec3 {
        self.anchor
            .and_then(|t| targets.get(t, joint::PELVIS))
            .map_or(DVec3::ZERO, |p| DVec3::new(p.x as f64, 0.0, p.z as f64))
    }

    /// A world target's x/z in the canonical frame, relative to the anchor when there is one.
    fn canonical(&self, targets: &ControlTargets, x: f32, z: f32) -> DVec3 {
        self.to_canonical() * (DVec3::new(x as f64, 0.0, z as f64) - self.anchor_point(targets))
    }

    fn root_targets(&self, targets: &ControlTargets) -> RootTargets {
        let mut root = RootTargets::none(targets.frames());
        root.relative = self.anchor.is_some();
        for t in 0..targets.frames() {
            if let Some(p) = targets.get(t, joint::PELVIS) {
                let c = self.canonical(targets, p.x, p.z);
                root.position[t] = Some([c.x, c.z]);
            }
        }
        root
    }

    fn joint_targets(&self, targets: &ControlTargets) -> Vec<JointTarget> {
        (0..targets.frames())
            .flat_map(|t| (0..JOINTS).map(move |j| (t, j)))
            .filter_map(|(t, j)| {
                let p = targets.get(t, j)?;
                // The pelvis' x/z are the root path's; only its height is left to impose.
                if j == joint::PELVIS && p.y.is_none() {
                    return None;
                }
                let c = self.canonical(targets, p.x, p.z);
                Some(JointTarget {
                    row: t,
                    joint: j,
                    x: c.x,
                    y: p.y.map(f64::from),
                    z: c.z,
                })
            })
            .collect()
    }

    /// The sample's joints in the targets' world: turned back by `yaw`, the anchor frame's
    /// root on the anchor's target.
    fn place(&self, features: &Features, targets: &ControlTargets) -> Vec<[Vec3; JOINTS]> {
        let canonical = recover_from_ric_f64(features);
        let frame = match self.anchor {
            Some(a) => {
                let root = canonical[a][0];
                let turned = DQuat::from_rotation_y(self.yaw) * DVec3::new(root.x, 0.0, root.z);
                WorldFrame::placed(self.yaw, self.anchor_point(targets) - turned)
            }
            None => WorldFrame::CANONICAL,
        };
        frame
            .to_world(&canonical)
            .iter()
            .map(|f| f.map(|p| p.as_vec3()))
            .collect()
    }
}
