//! Writes the motions of `generate` and `edit` to every `--out` as a group: each file
//! goes to a hidden temp sibling first and all are renamed only when every one was written
//! (DESIGN.md §Errors: no output unless all outputs can be). Formats as `generate`'s: `.npy`
//! joints (T, 22, 3) or features with `--features`, `.bvh`, `.gif`, `.png` keyframe strip, plus
//! an optional JSON side report.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use glam::Vec3;
use semboost_enhance::bvh::{
    bvh_from_joints, bvh_from_rotations, write_bvh_file, Bvh, ExportUnits,
};
use semboost_enhance::features::{recover_rotations_269, FEATURE_DIM_269};
use semboost_enhance::io::npy::{self, Features};
use semboost_enhance::io::{check_output_paths, OutputGroup};
use semboost_enhance::skeleton::{FPS, JOINTS, TARGET_OFFSETS};

use crate::render::{render_gif, render_strip, RenderOptions};

/// Side of a GIF frame / strip panel.
const RENDER_SIZE: u32 = 320;
/// Panels of a keyframe strip.
const STRIP_PANELS: usize = 8;

/// What one `--out` path becomes.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum OutputKind {
    Npy,
    Bvh,
    Gif,
    Png,
}

/// The kind of `path` by extension; an unknown one, a missing directory or a folder is an error.
pub fn output_kind(path: &Path) -> anyhow::Result<OutputKind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let kind = match ext.as_deref() {
        Some("npy") => OutputKind::Npy,
        Some("bvh") => OutputKind::Bvh,
        Some("gif") => OutputKind::Gif,
        Some("png") => OutputKind::Png,
        _ => bail!(
            "{}: unknown output format (use .npy, .bvh, .gif or .png)",
            path.display()
        ),
    };
    semboost_enhance::io::check_output_path(path)?;
    Ok(kind)
}

/// The motion to write.
pub struct MotionOutput<'a> {
    pub joints: &'a [[Vec3; JOINTS]],
    pub features: &'a Features,
    /// GIF / strip title.
    pub caption: String,
    /// `.npy` gets features instead of joints.
    pub write_features: bool,
}

/// Writes `motion` to every path of `outs` and `report` (JSON text) to `report_path`, all or
/// nothing.
pub fn write_all(
    outs: &[PathBuf],
    motion: &MotionOutput<'_>,
    report: Option<(&Path, &str)>,
) -> anyhow::Result<()> {
    let files: Vec<(PathBuf, &MotionOutput<'_>)> =
        outs.iter().map(|out| (out.clone(), motion)).collect();
    write_files(&files, report)
}

/// Writes each motion to its path and `report` (JSON text) to its path, all or nothing: every
/// file goes to a temp sibling first, and only when all were written are they renamed.
pub fn write_files(
    files: &[(PathBuf, &MotionOutput<'_>)],
    report: Option<(&Path, &str)>,
) -> anyhow::Result<()> {
    check_output_paths(
        files
            .iter()
            .map(|(out, _)| out.as_path())
            .chain(report.map(|(path, _)| path)),
    )?;
    let mut group = OutputGroup::new();
    for (out, motion) in files {
        let kind = output_kind(out)?;
        group
            .stage(out, |tmp| write_one(tmp, kind, motion))
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if let Some((path, text)) = report {
        group
            .stage(path, |tmp| std::fs::write(tmp, text))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    group.commit()?;
    Ok(())
}

/// The motion's BVH: 269-wide models carry their own joint rotations (driven along the output's
/// root path), 263 gets a fit to the output's joints — so a cleaned-up motion's BVH is the
/// cleaned one.
fn motion_bvh(motion: &MotionOutput<'_>) -> anyhow::Result<Bvh> {
    let units = ExportUnits::Centimetres;
    Ok(match motion.features.dim {
        FEATURE_DIM_269 => {
            let rotations = recover_rotations_269(motion.features)?;
            let root: Vec<_> = motion.joints.iter().map(|frame| frame[0]).collect();
            bvh_from_rotations(&rotations, &root, &TARGET_OFFSETS, FPS, units)
        }
        _ => bvh_from_joints(motion.joints, FPS, units),
    })
}

fn write_one(path: &Path, kind: OutputKind, motion: &MotionOutput<'_>) -> anyhow::Result<()> {
    match kind {
        OutputKind::Npy if motion.write_features => npy::write_features(path, motion.features)?,
        OutputKind::Npy => npy::write_joints(path, motion.joints)?,
        OutputKind::Bvh => write_bvh_file(path, &motion_bvh(motion)?)?,
        OutputKind::Gif | OutputKind::Png => {
            let options = RenderOptions {
                size: RENDER_SIZE,
                fps: FPS,
                caption: Some(motion.caption.clone()),
            };
            if kind == OutputKind::Gif {
                render_gif(motion.joints, &options, path)?;
            } else {
                render_strip(motion.joints, &options, STRIP_PANELS, path)?;
            }
        }
    }
    Ok(())
}
