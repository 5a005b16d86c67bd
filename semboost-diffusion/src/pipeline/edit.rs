//! Editing with a checkpoint, two ways (the algorithm and its reference are [`crate::edit`]'s):
//!
//! * [`LoadedModel::edit_features`] is MDM's edit on features: what the mask keeps, the
//!   regenerated rest, the canonical frame, as `sample/edit.py` returns it.
//! * [`LoadedModel::edit_motion`] is the edit a user of joints and BVH wants (issue #40): the
//!   source's frame count, in the source's world (place, heading, floor), every kept frame and
//!   kept joint where it was. The features are inpainted as MDM does, a [`RootPath`] makes the
//!   regenerated root arrive where the next kept frame is (inpainting keeps the kept frames'
//!   root *steps*, not their places), the result is placed back by the source's
//!   [`WorldFrame`] and spliced into the source ([`semboost_motion::splice`]: the few
//!   millimetres between a clip and its own retargeted features put back and carried to the
//!   regenerated joints). Kept joints keep the root path with them (rotation and ground
//!   velocity), since a kept hand is only where it was if the body under it is.
//!
//! Edits are never cleaned up: they keep what they keep.

use std::ops::{ControlFlow, Range};

use glam::{DVec3, Quat, Vec3};
use semboost_model::text::validate_captions;
use semboost_motion::features::{
    features_263, features_269, layout_263, recover_from_ric_extended_f64, recover_from_ric_f64,
    Features, JointSet, Representation, WorldFrame,
};
use semboost_motion::skeleton::JOINTS;
use semboost_motion::splice::{splice, KeptJoints, SpliceReport};

use super::{GeneratedMotion, LoadedModel};
use crate::edit::edit_sample;
use crate::error::{DiffusionError, Result};
use crate::inpaint::KeepMask;
use crate::root_path::{integrate, RootPath, RootTargets};
use crate::sampler::{SampleProgress, Sampler, SamplerConfig};

/// What [`LoadedModel::edit_motion`] starts from.
#[derive(Clone, Debug)]
pub enum EditSource {
    /// Joints `(T, 22)` in their own world (metres, Y up), with the local joint rotations a 269
    /// checkpoint needs (BVH input carries them).
    Joints {
        joints: Vec<[Vec3; JOINTS]>,
        rotations: Option<Vec<[Quat; JOINTS]>>,
    },
    /// Denormalised features of the checkpoint's width (a features file: its frame is the
    /// canonical one, or the 269 root slot's heading).
    Features(Features),
}

/// What to keep of an [`EditSource`] and what to make of the rest.
#[derive(Clone, Copy, Debug)]
pub struct EditRequest<'a> {
    /// The caption of the regenerated part.
    pub text: &'a str,
    /// Kept frames of the source (joint frames, or rows of a features source), half-open.
    pub keep_frames: &'a [Range<usize>],
    /// Joints kept in every frame.
    pub keep_joints: Option<JointSet>,
}

/// An edit in the source's world.
#[derive(Clone, Debug)]
pub struct EditedMotion {
    /// Features (the model's rows: T − 1 for a joints source of T frames) and joints (T frames,
    /// the source's world).
    pub motion: GeneratedMotion,
    /// How far the kept joints recovered from the edited features were from the source before
    /// the splice put them back (the representation's round trip, not the model's).
    pub splice: SpliceReport,
    /// Share of the feature entries regenerated.
    pub regenerated_share: f64,
}

impl EditSource {
    /// Frames of the motion (joint frames, or feature rows).
    pub fn frames(&self) -> usize {
        match self {
            EditSource::Joints { joints, .. } => joints.len(),
            EditSource::Features(f) => f.frames(),
        }
    }
}

/// Every keep range is non-empty and inside `0..frames`.
fn check_keep_ranges(ranges: &[Range<usize>], frames: usize) -> Result<()> {
    match ranges.iter().find(|r| r.start >= r.end || r.end > frames) {
        Some(r) => Err(DiffusionError::input(format!(
            "keep range {}-{} is empty or outside the input's frames 0-{frames} (ranges are start-end with end excluded)",
            r.start, r.end
        ))),
        None => Ok(()),
    }
}

/// An [`EditSource`] as the model sees it and as the result is placed.
struct Prepared {
    features: Features,
    /// The source's joints in its world, one per output frame.
    source: Vec<[DVec3; JOINTS]>,
    world: WorldFrame,
    /// Whether the features are one row short of the frames (a joints source).
    extended: bool,
}

impl LoadedModel {
    /// Regenerates what `keep` leaves free of `known` (denormalised features of this
    /// checkpoint's width, at most its window long) from `text`, exactly as MDM's `edit.py`
    /// (canonical frame, no placement). Everything is validated first; the same
    /// `sampler.seed` gives the same motion on the same backend.
    ///
    /// # Shapes
    /// - `known`: `(T, F)` with F = the checkpoint's width, T ≤ its window; `keep`: `(T, F)`
    /// - output: T rows
    pub fn edit_features(
        &self,
        known: &Features,
        keep: &KeepMask,
        text: &str,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<GeneratedMotion> {
        let rows = self.edit_rows(known, keep, text, None, sampler, progress)?;
        self.to_motion(text, rows)
    }

    /// The edit of `source` that `request` describes, in the source's world (module docs).
    /// Everything is validated before sampling.
    ///
    /// # Shapes
    /// - `source`: T joint frames (or T feature rows), T ≤ the window (+ 1 for joints)
    /// - output joints: T frames
    pub fn edit_motion(
        &self,
        source: &EditSource,
        request: &EditRequest<'_>,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<EditedMotion> {
        validate_captions(&[request.text]).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        check_keep_ranges(request.keep_frames, source.frames())?;
        let prepared = self.prepare(source)?;
        let frames = prepared.source.len();
        let rows = prepared.features.frames();
        let keep = self.keep_mask(&prepared.features, request)?;
        let root_path = self.edit_root_path(&prepared.features, &keep, request, frames)?;
        let sampled = self.edit_rows(
            &prepared.features,
            &keep,
            request.text,
            root_path.as_ref(),
            sampler,
            progress,
        )?;
        let features = self.denormalized(request.text, sampled)?;
        let canonical = if prepared.extended {
            recover_from_ric_extended_f64(&features)
        } else {
            recover_from_ric_f64(&features)
        };
        let as_f32 = |p: &[[DVec3; JOINTS]]| -> Vec<[Vec3; JOINTS]> {
            p.iter().map(|f| f.map(|v| v.as_vec3())).collect()
        };
        self.check_in_box(request.text, &as_f32(&canonical))?;
        let regenerated = prepared.world.to_world(&canonical);
        let mut kept = KeptJoints::none(frames);
        for r in request.keep_frames {
            kept = kept.keep_frames(r.clone());
        }
        if let Some(joints) = request.keep_joints {
            kept = kept.keep_joints(&joints.0);
        }
        let (joints, report) = splice(&prepared.source, &regenerated, &kept);
        let (_, free) = keep.counts();
        Ok(EditedMotion {
            motion: GeneratedMotion {
                text: request.text.to_string(),
                features,
                joints: as_f32(&joints),
            },
            splice: report,
            regenerated_share: free as f64 / (rows * keep.dim()) as f64,
        })
    }

    /// The input's width is the checkpoint's and its length fits the window.
    pub fn check_edit_input(&self, known: &Features, keep: &KeepMask) -> Result<()> {
        let dim = self.stats.mean.len();
        if known.dim != dim {
            return Err(DiffusionError::input(format!(
                "the input has {}-wide features but this checkpoint's are {dim} wide",
                known.dim
            )));
        }
        let (frames, window) = (known.frames(), self.max_frames());
        if frames == 0 || frames > window {
            return Err(DiffusionError::input(format!(
                "the input has {frames} frames; this checkpoint edits 1..={window} frames (its window)"
            )));
        }
        if keep.frames() != frames || keep.dim() != dim {
            return Err(DiffusionError::input(format!(
                "keep mask is {}×{}, the input {frames}×{dim}",
                keep.frames(),
                keep.dim()
            )));
        }
        Ok(())
    }

    /// Validated inpainted sampling of `known` (denormalised) → normalised rows.
    fn edit_rows(
        &self,
        known: &Features,
        keep: &KeepMask,
        text: &str,
        root_path: Option<&RootPath>,
        sampler: &SamplerConfig,
        progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
    ) -> Result<Vec<f32>> {
        validate_captions(&[text]).map_err(|e| DiffusionError::Data(Box::new(e)))?;
        self.check_edit_input(known, keep)?;
        keep.check_useful()?;
        let schedule = self.config.diffusion.build()?;
        let sampler = Sampler::new(&schedule, sampler.clone())?;
        let condition = self.encode_texts(&[text])?;
        let mut normalised = known.clone();
        self.stats.normalize(&mut normalised);
        edit_sample(
            &self.model,
            &sampler,
            &condition,
            &normalised.data,
            keep,
            root_path.map(|r| r as _),
            progress,
        )
    }

    fn prepare(&self, source: &EditSource) -> Result<Prepared> {
        let width = self.stats.mean.len();
        let data = |e: semboost_motion::features::FeatureError| DiffusionError::Data(Box::new(e));
        match source {
            EditSource::Joints { joints, rotations } => {
                let features = match (Representation::of_width(width).map_err(data)?, rotations)
                {
                    (Representation::Hml263, _) => features_263(joints).map_err(data)?,
                    (Representation::Rot269, Some(rotations)) => {
                        features_269(joints, rotations).map_err(data)?
                    }
                    (Representation::Rot269, None) => {
                        return Err(DiffusionError::input(format!(
                            "joints carry no rotations but this checkpoint needs {width}-wide features; give a .bvh or a features .npy"
                        )))
                    }
                };
                Ok(Prepared {
                    features,
                    source: joints.iter().map(|f| f.map(|p| p.as_dvec3())).collect(),
                    world: WorldFrame::of_clip(joints).map_err(data)?,
                    extended: true,
                })
            }
            EditSource::Features(features) => {
                features.validate(&[width]).map_err(data)?;
                let world = WorldFrame::of_features(features).map_err(data)?;
                Ok(Prepared {
                    source: world.to_world(&recover_from_ric_f64(features)),
                    features: features.clone(),
                    world,
                    extended: false,
                })
            }
        }
    }

    /// The feature mask of `request`: kept frames (as rows), kept joints' columns and, with kept
    /// joints but a free pelvis, the root path's columns.
    fn keep_mask(&self, features: &Features, request: &EditRequest<'_>) -> Result<KeepMask> {
        let (rows, width) = (features.frames(), features.dim);
        let as_rows: Vec<Range<usize>> = request
            .keep_frames
            .iter()
            .map(|r| r.start..r.end.min(rows))
            .filter(|r| !r.is_empty())
            .collect();
        let mut keep = KeepMask::none(rows, width).keep_frames(&as_rows)?;
        if let Some(joints) = request.keep_joints {
            let data = |e| DiffusionError::Data(Box::new(e));
            let mut columns = joints.feature_columns(width).map_err(data)?;
            if joints.0.iter().any(|&k| k) {
                columns[layout_263::ROOT_ROT_VEL.start..layout_263::ROOT_LIN_VEL.end].fill(true);
            }
            keep = keep.keep_columns(&columns)?;
        }
        Ok(keep)
    }

    /// The root path of an edit: the source's own headings and ground positions at every kept
    /// frame, the root velocities of the free rows as the correction's room (`None` when the
    /// root is kept everywhere).
    fn edit_root_path(
        &self,
        features: &Features,
        keep: &KeepMask,
        request: &EditRequest<'_>,
        frames: usize,
    ) -> Result<Option<RootPath>> {
        let rows = features.frames();
        let free: Vec<bool> = (0..rows)
            .map(|r| !keep.is_kept(r, layout_263::ROOT_ROT_VEL.start))
            .collect();
        if !free.iter().any(|&f| f) {
            return Ok(None);
        }
        let velocities: Vec<[f64; 3]> = (0..rows)
            .map(|r| {
                let row = features.row(r);
                [row[0] as f64, row[1] as f64, row[2] as f64]
            })
            .collect();
        let (heading, position) = integrate(&velocities);
        let target_frames = frames.min(rows + 1);
        let mut targets = RootTargets::none(target_frames);
        for t in request
            .keep_frames
            .iter()
            .flat_map(|r| r.clone())
            .filter(|&t| t < target_frames)
        {
            targets.heading[t] = Some(heading[t]);
            targets.position[t] = Some([position[t].x, position[t].z]);
        }
        let dims = [1, self.max_frames(), features.dim];
        RootPath::new(dims, free, targets, &self.stats).map(Some)
    }
}
