//! `semboost edit --input M.npy|M.bvh --keep-frames 0-40,100-120 [--keep-joints lower-body]
//! --text "…" --out OUT`: MDM-style editing (in-betweening, body-part editing) with a
//! checkpoint. The input becomes features of the checkpoint's width here; masks and sampling
//! are the libraries' ([`semboost_diffusion::edit`], [`JointSet`]).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use semboost_diffusion::edit::parse_frame_ranges;
use semboost_diffusion::KeepMask;
use semboost_diffusion::LoadedModel;
use semboost_motion::bvh::{import_bvh, read_bvh, ImportOptions};
use semboost_motion::features::Features;
use semboost_motion::features::{features_263, features_269, JointSet, FEATURE_DIM_263};
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy;
use semboost_motion::skeleton::JOINTS;
use semboost_render::{check_motion_outputs, write_motion_files, MotionFile};

use super::progress::steps_bar;
use super::sampling_args::SamplingArgs;

/// Edit a motion from text.
#[derive(Args, Debug)]
pub struct EditArgs {
    /// The motion: features .npy (T, F) of the checkpoint's width, joints .npy (T, 22, 3) (263
    /// checkpoints; T joint frames give T − 1 feature rows) or .bvh.
    #[arg(long)]
    pub input: PathBuf,
    /// Frames to keep, e.g. `0-40,100-120` (START-END, END excluded; frames = feature rows).
    #[arg(long)]
    pub keep_frames: Option<String>,
    /// Joints to keep in every frame: lower-body, upper-body or a comma list of HumanML3D joint
    /// names / indices (their feature columns; the root block goes with the pelvis, foot
    /// contacts with the ankles and feet).
    #[arg(long)]
    pub keep_joints: Option<String>,
    /// What the regenerated part should do.
    #[arg(long)]
    pub text: String,
    /// Output file(s): .npy, .bvh, .gif or .png; repeat for several formats.
    #[arg(long, required = true)]
    pub out: Vec<PathBuf>,
    /// Write raw (denormalised) features instead of joints to .npy outputs.
    #[arg(long)]
    pub features: bool,
    /// Checkpoint directory (default: the shipped demo model).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    #[command(flatten)]
    pub sampling: SamplingArgs,
}

pub fn run(args: EditArgs) -> anyhow::Result<()> {
    check_motion_outputs(&args.out, 1, None, &[args.input.as_path()])?;
    if args.text.trim().is_empty() {
        bail!("--text is empty; describe the motion, e.g. --text \"a person waves\"");
    }
    if args.keep_frames.is_none() && args.keep_joints.is_none() {
        bail!("nothing to keep: give --keep-frames (e.g. 0-40,100-120) and/or --keep-joints (lower-body, upper-body or a list)");
    }
    let ranges = args
        .keep_frames
        .as_deref()
        .map(parse_frame_ranges)
        .transpose()?;
    let joints = args
        .keep_joints
        .as_deref()
        .map(JointSet::parse)
        .transpose()?;
    args.sampling.check()?;
    let dir = semboost_diffusion::pipeline::checkpoint_or_default(args.checkpoint.as_deref())?;
    let model = LoadedModel::load(&dir, &crate::backend::device()?)?;
    let width = model.stats.mean.len();
    let known = load_features(&args.input, width)?;
    let mut keep = KeepMask::none(known.frames(), width);
    if let Some(ranges) = &ranges {
        keep = keep
            .keep_frames(ranges)
            .context(args.input.display().to_string())?;
    }
    if let Some(joints) = &joints {
        keep = keep.keep_columns(&joints.feature_columns(width)?)?;
    }
    model
        .check_edit_input(&known, &keep)
        .context(args.input.display().to_string())?;
    keep.check_useful()?;
    let sampler = args.sampling.config(&model);
    let bar = steps_bar(args.sampling.steps, "denoising steps");
    let motion = model.edit(&known, &keep, &args.text, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    let motion = motion?;
    let title = caption(&args);
    let file =
        MotionFile::new(&motion.joints, &motion.features, &title).npy_features(args.features);
    let files: Vec<(PathBuf, MotionFile<'_>)> =
        args.out.iter().map(|out| (out.clone(), file)).collect();
    write_motion_files(&files, None)?;
    let (kept, free) = keep.counts();
    for out in &args.out {
        println!(
            "wrote {} ({} frames, {:.0}% of the features regenerated, {:?})",
            out.display(),
            motion.joints.len(),
            100.0 * free as f64 / (kept + free) as f64,
            args.text
        );
    }
    Ok(())
}

fn caption(args: &EditArgs) -> String {
    let mut kept = Vec::new();
    if let Some(f) = &args.keep_frames {
        kept.push(format!("frames {f}"));
    }
    if let Some(j) = &args.keep_joints {
        kept.push(j.clone());
    }
    format!("{} (kept {})", args.text.trim(), kept.join(", "))
}

/// The input as features `width` wide: features as they are, joints through HumanML3D's
/// pipeline (263 only), BVH through import (263 or, with its rotations, 269).
fn load_features(path: &Path, width: usize) -> anyhow::Result<Features> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let what = || path.display().to_string();
    if ext == "bvh" {
        let bvh = read_bvh(path)?;
        let m = import_bvh(&bvh, &ImportOptions::default()).map_err(|e| e.in_file(path))?;
        return Ok(if width == FEATURE_DIM_263 {
            features_263(&m.joints).with_context(what)?
        } else {
            features_269(&m.joints, &m.rotations).with_context(what)?
        });
    }
    let array = npy::read_array(path)?;
    match array.shape.as_slice() {
        [_, f] if *f == width => Ok(Features {
            dim: width,
            data: array.data,
        }),
        [_, f] => bail!(
            "{}: features are {f} wide but the checkpoint's are {width} wide",
            path.display()
        ),
        [_, j, 3] if *j == JOINTS && width == FEATURE_DIM_263 => {
            features_263(&motion_npy::joints_from_flat(&array.data)).with_context(what)
        }
        [_, j, 3] if *j == JOINTS => bail!(
            "{}: joints carry no rotations but the checkpoint needs {width}-wide features; give a .bvh or a features .npy",
            path.display()
        ),
        shape => bail!(
            "{}: shape {shape:?} is neither features (T, {width}) nor joints (T, 22, 3)",
            path.display()
        ),
    }
}
