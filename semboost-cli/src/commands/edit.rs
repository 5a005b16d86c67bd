//! `semboost edit --input M.npy|M.bvh --keep-frames 0-40,100-120 [--keep-joints lower-body]
//! --text "…" --out OUT`: MDM-style editing (in-betweening, body-part editing) with a
//! checkpoint, in the input's world ([`LoadedModel::edit_motion`]). This file reads the input
//! and writes the files; masks, sampling and placement are the libraries'.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use semboost_diffusion::edit::parse_frame_ranges;
use semboost_diffusion::pipeline::{EditRequest, EditSource};
use semboost_diffusion::LoadedModel;
use semboost_motion::bvh::{import_bvh, read_bvh, ImportOptions};
use semboost_motion::features::{Features, JointSet};
use semboost_motion::io::motion_npy;
use semboost_motion::io::npy;
use semboost_motion::skeleton::JOINTS;
use semboost_render::{check_motion_outputs, write_motion_files, MotionFile};

use super::progress::steps_bar;
use super::sampling_args::SamplingArgs;

/// Edit a motion from text.
#[derive(Args, Debug)]
pub struct EditArgs {
    /// The motion: joints .npy (T, 22, 3) or .bvh (the edit comes back with its T frames, in
    /// its world), or features .npy (T, F) of the checkpoint's width.
    #[arg(long)]
    pub input: PathBuf,
    /// Frames to keep, e.g. `0-40,100-120` (START-END, END excluded; they come back within 1 mm).
    #[arg(long)]
    pub keep_frames: Option<String>,
    /// Joints to keep in every frame: lower-body, upper-body or a comma list of HumanML3D joint
    /// names / indices (their feature columns and the root path under them; the root height
    /// goes with the pelvis, foot contacts with the ankles and feet).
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
        .transpose()?
        .unwrap_or_default();
    let joints = args
        .keep_joints
        .as_deref()
        .map(JointSet::parse)
        .transpose()?;
    args.sampling.check()?;
    let dir = semboost_diffusion::pipeline::checkpoint_or_default(args.checkpoint.as_deref())?;
    let model = LoadedModel::load(&dir, &crate::backend::device()?)?;
    let source = load_source(&args.input, model.stats.mean.len())?;
    let request = EditRequest {
        text: &args.text,
        keep_frames: &ranges,
        keep_joints: joints,
    };
    let sampler = args.sampling.config(&model);
    let bar = steps_bar(args.sampling.steps, "denoising steps");
    let edited = model.edit_motion(&source, &request, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    let edited = edited.with_context(|| args.input.display().to_string())?;
    let motion = &edited.motion;
    let title = caption(&args);
    let file =
        MotionFile::new(&motion.joints, &motion.features, &title).npy_features(args.features);
    let files: Vec<(PathBuf, MotionFile<'_>)> =
        args.out.iter().map(|out| (out.clone(), file)).collect();
    write_motion_files(&files, None)?;
    for out in &args.out {
        println!(
            "wrote {} ({} frames, {:.0}% of the features regenerated, kept joints put back by up to {:.1} mm, {:?})",
            out.display(),
            motion.joints.len(),
            100.0 * edited.regenerated_share,
            1e3 * edited.splice.max_kept_correction_m,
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

/// The input as the library takes it: a features .npy as it is, joints .npy and BVH as joints
/// in their world (BVH with its rotations, for 269 checkpoints).
fn load_source(path: &Path, width: usize) -> anyhow::Result<EditSource> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "bvh" {
        let bvh = read_bvh(path)?;
        let m = import_bvh(&bvh, &ImportOptions::default()).map_err(|e| e.in_file(path))?;
        return Ok(EditSource::Joints {
            joints: m.joints,
            rotations: Some(m.rotations),
        });
    }
    let array = npy::read_array(path)?;
    match array.shape.as_slice() {
        [_, f] if *f == width => Ok(EditSource::Features(Features {
            dim: width,
            data: array.data,
        })),
        [_, f] => bail!(
            "{}: features are {f} wide but the checkpoint's are {width} wide",
            path.display()
        ),
        [_, j, 3] if *j == JOINTS => Ok(EditSource::Joints {
            joints: motion_npy::joints_from_flat(&array.data),
            rotations: None,
        }),
        shape => bail!(
            "{}: shape {shape:?} is neither features (T, {width}) nor joints (T, 22, 3)",
            path.display()
        ),
    }
}
