//! `semboost generate --text "..." --out PATH`: text → motion with a trained checkpoint (the
//! shipped model by default). Output by extension: `.npy` joints (T, 22, 3) (or raw features
//! with `--features`), `.bvh`, `.gif` (animated stick figure), `.png` (keyframe strip), all
//! written by `semboost-render`'s exporter: every file or none. Sampling, cleanup and the files
//! are the libraries'; this module parses, checks and prints.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::bail;
use semboost_diffusion::pipeline::{frames_for_seconds, GeneratedMotion};
use semboost_diffusion::sampling::default_frames;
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
        return long_motion::run(&args, captions);
    }
    check_single(&args)?;
    let texts = prompts(&args)?;
    args.sampling.check()?;
    check_motion_count(texts.len(), args.num_samples)?;
    let inputs: Vec<&Path> = args.prompts.as_deref().into_iter().collect();
    let files = check_motion_outputs(&args.out, texts.len() * args.num_samples, None, &inputs)?;
    warn_features_without_npy(&args);
    let model = args.load_model()?;
    let frames = match (&args.length, &args.seconds) {
        (Some(n), _) => n.single()?,
        (None, Some(s)) => frames_for_seconds(s.single()?)?,
        (None, None) => default_frames(model.max_frames()),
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
    let motions = model.generate(&batch, frames, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    write_motions(&args, &files, &motions?)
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
