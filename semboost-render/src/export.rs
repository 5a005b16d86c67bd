//! The one exporter: a motion becomes the bytes of a `.npy`, `.bvh`, `.gif` or `.png` file here,
//! and nowhere else, so `semboost generate`, `semboost edit`, `semboost serve`'s downloads and a
//! library user get the same bytes for the same motion (docs/design.md §Layers).
//!
//! - `.npy`: joints `(T, 22, 3)` float32, or the denormalised features `(T, F)` on request;
//! - `.bvh`: 269-wide motions carry their own joint rotations (driven along the output's root
//!   path), 263 gets a fit to the output's joints, so a cleaned-up motion's BVH is the cleaned one
//!   (centimetres, the unit Blender and most viewers expect);
//! - `.gif`: the animated stick figure ([`crate::gif_bytes`]), `.png`: the keyframe strip.
//!
//! [`write_motion_files`] writes several motions × formats all or nothing (an
//! [`OutputGroup`]: temp siblings, renamed together at the end).

use std::path::{Path, PathBuf};

use glam::Vec3;
use semboost_motion::bvh::{bvh_from_joints, bvh_from_rotations, write_bvh, Bvh, ExportUnits};
use semboost_motion::features::{recover_rotations_269, Features, FEATURE_DIM_269};
use semboost_motion::io::motion_npy::joints_to_flat;
use semboost_motion::io::npy;
use semboost_motion::io::{check_output_path, check_outputs, OutputGroup, OutputSpec};
use semboost_motion::skeleton::{FPS, JOINTS, TARGET_OFFSETS};

use crate::{gif_bytes, png_bytes, strip_canvas, RenderError, RenderOptions};

/// Side of an exported GIF frame / strip panel, in pixels.
pub const EXPORT_RENDER_SIZE: u32 = 320;
/// Panels of an exported keyframe strip.
pub const EXPORT_STRIP_PANELS: usize = 8;

/// A file format a motion is exported as, named by the output's extension.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum MotionFormat {
    Npy,
    Bvh,
    Gif,
    Png,
}

impl MotionFormat {
    /// Every format, in the order the docs list them.
    pub const ALL: [MotionFormat; 4] = [Self::Npy, Self::Bvh, Self::Gif, Self::Png];

    /// The format whose extension is `ext` (any case).
    pub fn from_extension(ext: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(ext))
    }

    /// The format `path` names by its extension, once the path can be an output (its folder
    /// exists, it is not a folder); an unknown extension is an error naming the path.
    pub fn of_output(path: &Path) -> Result<Self, RenderError> {
        let format = path
            .extension()
            .and_then(|e| e.to_str())
            .and_then(Self::from_extension)
            .ok_or_else(|| {
                RenderError::invalid(format!(
                    "{}: unknown output format (use .npy, .bvh, .gif or .png)",
                    path.display()
                ))
            })?;
        check_output_path(path)?;
        Ok(format)
    }

    pub fn extension(self) -> &'static str {
        match self {
            Self::Npy => "npy",
            Self::Bvh => "bvh",
            Self::Gif => "gif",
            Self::Png => "png",
        }
    }

    /// The `Content-Type` of the bytes.
    pub fn content_type(self) -> &'static str {
        match self {
            Self::Npy => "application/octet-stream",
            Self::Bvh => "text/plain; charset=utf-8",
            Self::Gif => "image/gif",
            Self::Png => "image/png",
        }
    }
}

/// Every extension a motion can be exported as, without the dot.
pub const MOTION_EXTENSIONS: [&str; 4] = ["npy", "bvh", "gif", "png"];

/// The file motion `k` of `count` goes to for the output `out`: `out` itself for one motion,
/// `STEM_k.EXT` beside it for several.
pub fn numbered_output(out: &Path, k: usize, count: usize) -> PathBuf {
    if count <= 1 {
        return out.to_path_buf();
    }
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}_{k}.{ext}"))
}

/// Checks before any work every file `count` motions will be written to, one per motion for
/// each of `outs` ([`numbered_output`]), plus `report` (a text file, any extension): a known
/// format, an existing folder, no two outputs naming one file (`t.npy` and `./t.npy` included),
/// none of them one of `inputs`. Returns the motion files, motion by motion.
pub fn check_motion_outputs(
    outs: &[PathBuf],
    count: usize,
    report: Option<&Path>,
    inputs: &[&Path],
) -> Result<Vec<Vec<PathBuf>>, RenderError> {
    for out in outs {
        MotionFormat::of_output(out)?;
    }
    let files: Vec<Vec<PathBuf>> = (0..count)
        .map(|k| {
            outs.iter()
                .map(|out| numbered_output(out, k, count))
                .collect()
        })
        .collect();
    let mut specs: Vec<OutputSpec<'_>> = files
        .iter()
        .flatten()
        .map(|path| OutputSpec::new(path, "--out", &MOTION_EXTENSIONS))
        .collect();
    specs.extend(report.map(|path| OutputSpec::new(path, "--json", &[])));
    check_outputs(&specs, inputs)?;
    Ok(files)
}

/// The motion to export.
#[derive(Clone, Copy, Debug)]
pub struct MotionFile<'a> {
    /// Joint positions `(T, 22, 3)`, metres, Y up (after any cleanup).
    pub joints: &'a [[Vec3; JOINTS]],
    /// The denormalised features the joints were recovered from.
    pub features: &'a Features,
    /// GIF / strip title.
    pub caption: &'a str,
    /// `.npy` gets the features instead of the joints.
    pub npy_features: bool,
}

impl<'a> MotionFile<'a> {
    /// A motion whose `.npy` is its joints.
    pub fn new(joints: &'a [[Vec3; JOINTS]], features: &'a Features, caption: &'a str) -> Self {
        Self {
            joints,
            features,
            caption,
            npy_features: false,
        }
    }

    /// `.npy` outputs get the features instead of the joints when `yes`.
    pub fn npy_features(self, yes: bool) -> Self {
        Self {
            npy_features: yes,
            ..self
        }
    }
}

/// The bytes of `motion` as a `format` file.
pub fn encode(format: MotionFormat, motion: &MotionFile<'_>) -> Result<Vec<u8>, RenderError> {
    let motion_error = |e: &dyn std::fmt::Display| RenderError::Motion(e.to_string());
    match format {
        MotionFormat::Npy if motion.npy_features => {
            let f = motion.features;
            npy::f32_bytes("features.npy", &[f.frames(), f.dim], &f.data)
                .map_err(|e| motion_error(&e))
        }
        MotionFormat::Npy => npy::f32_bytes(
            "joints.npy",
            &[motion.joints.len(), JOINTS, 3],
            &joints_to_flat(motion.joints),
        )
        .map_err(|e| motion_error(&e)),
        MotionFormat::Bvh => {
            let mut out = Vec::new();
            write_bvh(&mut out, &motion_bvh(motion)?).map_err(|e| motion_error(&e))?;
            Ok(out)
        }
        MotionFormat::Gif => gif_bytes(motion.joints, &render_options(motion)),
        MotionFormat::Png => png_bytes(&strip_canvas(
            motion.joints,
            &render_options(motion),
            EXPORT_STRIP_PANELS,
        )?),
    }
}

/// The motion's BVH skeleton and channels (see the module docs for 263 vs 269).
pub fn motion_bvh(motion: &MotionFile<'_>) -> Result<Bvh, RenderError> {
    let units = ExportUnits::Centimetres;
    Ok(match motion.features.dim {
        FEATURE_DIM_269 => {
            let rotations = recover_rotations_269(motion.features)
                .map_err(|e| RenderError::Motion(e.to_string()))?;
            let root: Vec<_> = motion.joints.iter().map(|frame| frame[0]).collect();
            bvh_from_rotations(&rotations, &root, &TARGET_OFFSETS, FPS, units)
        }
        _ => bvh_from_joints(motion.joints, FPS, units),
    })
}

fn render_options(motion: &MotionFile<'_>) -> RenderOptions {
    RenderOptions {
        size: EXPORT_RENDER_SIZE,
        fps: FPS,
        caption: Some(motion.caption.to_string()),
    }
}

/// Writes each motion to its path (format by extension) and `report` (text) to its path, all
/// or nothing: every file goes to a temp sibling first, and only when all were written are they
/// renamed over their targets. Returns the paths written.
pub fn write_motion_files(
    files: &[(PathBuf, MotionFile<'_>)],
    report: Option<(&Path, &str)>,
) -> Result<Vec<PathBuf>, RenderError> {
    let mut specs: Vec<OutputSpec<'_>> = files
        .iter()
        .map(|(out, _)| OutputSpec::new(out, "--out", &MOTION_EXTENSIONS))
        .collect();
    specs.extend(report.map(|(path, _)| OutputSpec::new(path, "--json", &[])));
    check_outputs(&specs, &[])?;
    let formats = files
        .iter()
        .map(|(out, _)| MotionFormat::of_output(out))
        .collect::<Result<Vec<_>, _>>()?;
    let mut group = OutputGroup::new();
    for ((out, motion), format) in files.iter().zip(formats) {
        let bytes = encode(format, motion).map_err(|e| in_file(out, e))?;
        stage(&mut group, out, &bytes)?;
    }
    if let Some((path, text)) = report {
        stage(&mut group, path, text.as_bytes())?;
    }
    Ok(group.commit()?)
}

fn stage(group: &mut OutputGroup, path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    group
        .stage(path, |tmp| std::fs::write(tmp, bytes))
        .map_err(|source| RenderError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// An encoding error, prefixed with the output it was for.
fn in_file(path: &Path, e: RenderError) -> RenderError {
    match e {
        RenderError::Invalid(m) => RenderError::Invalid(format!("{}: {m}", path.display())),
        RenderError::Motion(m) => RenderError::Motion(format!("{}: {m}", path.display())),
        other => other,
    }
}
