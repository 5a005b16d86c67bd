//! `semboost generate --text "..." --out PATH`: text → motion with a trained checkpoint (the
//! shipped model by default). Output by extension: `.npy` joints (T, 22, 3) (or raw features
//! with `--features`), `.bvh`, `.gif` (animated stick figure), `.png` (keyframe strip), all
//! written by `semboost-render`'s exporter: every file or none. Sampling, cleanup and the files
//! are the libraries'; this module parses, checks and prints. `--trajectory` / `--control`
//! place the motion on world-space targets ([`LoadedModel::generate_controlled`]).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use semboost_diffusion::pipeline::{frames_for_seconds, GeneratedMotion};
use semboost_diffusion::sampling::default_frames;
use semboost_diffusion::{LoadedModel, SampleProgress, SamplerConfig};
use semboost_motion::control::ControlTargets;
use semboost_motion::io::npy;
use semboost_motion::skeleton::FPS;
use semboost_render::{check_motion_outputs, write_motion_files, MotionFile};

use super::generate_args::{
    check_motion_count, check_single, long_captions, prompts, warn_features_without_npy,
    GenerateArgs,
};
use super::long_motion;
use super::progress::steps_bar;

pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    if let Some(captions) = long_captions(&args)? {
        if args.control.file().is_some() {
            bail!("--trajectory and --control apply to one caption at a time, not to long motions (several captions)");
        }
        return long_motion::run(&args, captions);
    }
    check_single(&args)?;
    let texts = prompts(&args)?;
    args.sampling.check()?;
    check_motion_count(texts.len(), args.num_samples)?;
    let inputs: Vec<&Path> = args
        .prompts
        .as_deref()
        .into_iter()
        .chain(args.control.file())
        .collect();
    let files = check_motion_outputs(&args.out, texts.len() * args.num_samples, None, &inputs)?;
    warn_features_without_npy(&args);
    let targets = args
        .control
        .file()
        .map(|path| read_targets(path, &args))
        .transpose()?;
    let model = args.load_model()?;
    let frames = match (&args.length, &args.seconds, &targets) {
        (Some(n), _, _) => n.single()?,
        (None, Some(s), _) => frames_for_seconds(s.single()?)?,
        (None, None, Some(t)) => t.frames(),
        (None, None, None) => default_frames(model.max_frames()),
    };
    if frames == 0 || frames > model.max_frames() {
        bail!(
            "length {frames} frames ({:.2} s) is outside 1..={} frames, the maximum of {} ({:.2} s at 20 fps)",
            frames as f64 / FPS as f64,
            model.max_frames(),
            model.dir.display(),
            model.max_frames() as f64 / FPS as f64
        );
    }
    let sampler = args.sampling.config(&model);
    let batch: Vec<&str> = texts
        .iter()
        .flat_map(|t| std::iter::repeat_n(t.as_str(), args.num_samples))
        .collect();
    for warning in model.caption_warnings(&texts.iter().map(String::as_str).collect::<Vec<_>>())? {
        eprintln!("warning: {warning}");
    }
    let bar = steps_bar(args.sampling.steps, "denoising steps");
    let mut progress = |p: SampleProgress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    };
    let motions = match targets {
        Some(targets) => generate_controlled(
            &model,
            &batch,
            &targets.with_frames(frames),
            &sampler,
            &mut progress,
        ),
        None => Ok(model.generate(&batch, frames, &sampler, &mut progress)?),
    };
    bar.finish_and_clear();
    write_motions(&args, &files, &motions?)
}

/// The `--trajectory` / `--control` file as targets.
fn read_targets(path: &Path, args: &GenerateArgs) -> anyhow::Result<ControlTargets> {
    let array = npy::read_array_with_nan(path)?;
    let targets = ControlTargets::from_array(&array.shape, &array.data)
        .with_context(|| path.display().to_string())?;
    if args.control.trajectory.is_some() && targets.has_joint_targets() {
        bail!(
            "{}: a --trajectory is (T, 2) or (T, 3); give (T, 22, 3) joint targets with --control",
            path.display()
        );
    }
    Ok(targets)
}

/// One controlled motion per caption of `batch`, each with its own seed (seed + k), so samples
/// of one caption differ as in a batch.
fn generate_controlled(
    model: &LoadedModel,
    batch: &[&str],
    targets: &ControlTargets,
    sampler: &SamplerConfig,
    progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
) -> anyhow::Result<Vec<GeneratedMotion>> {
    let mut motions = Vec::with_capacity(batch.len());
    for (k, text) in batch.iter().enumerate() {
        let sampler = SamplerConfig {
            seed: sampler.seed + k as u64,
            ..sampler.clone()
        };
        let controlled = model.generate_controlled(text, targets, &sampler, progress)?;
        eprintln!(
            "control: {} targets met within {:.1} mm (mean {:.2} mm)",
            controlled.errors.count,
            1e3 * controlled.errors.max_m,
            1e3 * controlled.errors.mean_m
        );
        if let Some(warning) = controlled.errors.warning() {
            eprintln!("warning: {warning}");
        }
        motions.push(controlled.motion);
    }
    Ok(motions)
}

/// Every `--out` of every motion (`files`, motion by motion), all or nothing.
fn write_motions(
    args: &GenerateArgs,
    files: &[Vec<PathBuf>],
    motions: &[GeneratedMotion],
) -> anyhow::Result<()> {
    let files: Vec<(PathBuf, MotionFile<'_>)> = motions
        .iter()
        .zip(files)
        .flat_map(|(m, paths)| {
            paths.iter().map(move |path| {
                (
                    path.clone(),
                    MotionFile::new(&m.joints, &m.features, &m.text).npy_features(args.features),
                )
            })
        })
        .collect();
    write_motion_files(&files, None)?;
    for (path, file) in &files {
        println!(
            "wrote {} ({} frames, {:?})",
            path.display(),
            file.joints.len(),
            file.caption
        );
    }
    Ok(())
}
