//! `semboost generate --text "..." --out PATH`: text → motion with a trained checkpoint (the
//! shipped demo model by default). Output by extension: `.npy` joints (T, 22, 3) (or raw
//! features with `--features`), `.bvh`, `.gif` (animated stick figure), `.png` (keyframe strip),
//! all written by [`super::motion_output`]: every file or none.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::{Args, ValueEnum};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::generate::{frames_for_seconds, GeneratedMotion};
use semboost_enhance::cleanup;
use semboost_enhance::limits::{MAX_MOTIONS, MAX_SAMPLES};
use semboost_enhance::skeleton::{FPS, JOINTS};
use semboost_model::text::read_caption_file;

use super::long_motion::{self, FrameList, LongMotionArgs, SecondsList};
use super::motion_output::{output_kind, write_files, MotionOutput};
use super::sampling_args::SamplingArgs;

/// Default length when neither --length nor --seconds is given (MDM's demo: 6 s at 20 fps,
/// capped by the model's window).
const DEFAULT_SECONDS: f64 = 6.0;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SamplerArg {
    Ddim,
    Ddpm,
}

/// Generate motions from text.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// The caption (or use --prompts). Several captions — `"A.|B.|C."` or --text repeated —
    /// make one long motion (DoubleTake), one segment per caption.
    #[arg(long, conflicts_with = "prompts")]
    pub text: Vec<String>,
    /// A text file with one caption per line (blank lines skipped).
    #[arg(long)]
    pub prompts: Option<PathBuf>,
    /// Length in frames (20 fps); `"120|100|120"` for a long motion's segments.
    #[arg(long, conflicts_with = "seconds", allow_hyphen_values = true)]
    pub length: Option<FrameList>,
    /// Length in seconds; `"6|5|6"` for a long motion's segments.
    #[arg(long, allow_hyphen_values = true)]
    pub seconds: Option<SecondsList>,
    #[command(flatten)]
    pub sampling: SamplingArgs,
    /// Samples per caption.
    #[arg(long, default_value_t = 1)]
    pub num_samples: usize,
    /// Write raw (denormalised) features instead of joints to .npy outputs.
    #[arg(long)]
    pub features: bool,
    /// Joints as the model made them: no foot-contact cleanup (smoothing, bone lengths, planted
    /// feet, floor; semboost_enhance::cleanup).
    #[arg(long)]
    pub raw_joints: bool,
    /// Output file(s): .npy, .bvh, .gif or .png; repeat for several formats. With several
    /// motions, `_<k>` is inserted before the extension.
    #[arg(long, required = true)]
    pub out: Vec<PathBuf>,
    /// Checkpoint directory (default: $SEMBOOST_MODEL_DIR, else the demo model built into the
    /// binary).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    #[command(flatten)]
    pub long: LongMotionArgs,
}

pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    if let Some(captions) = long_motion::long_captions(&args)? {
        return long_motion::run(&args, captions);
    }
    long_motion::check_single(&args)?;
    let texts = prompts(&args)?;
    for out in &args.out {
        output_kind(out)?;
    }
    args.sampling.check()?;
    check_motion_count(texts.len(), args.num_samples)?;
    warn_features_without_npy(&args);
    let dir = crate::shipped_model::checkpoint_or_default(args.checkpoint.as_deref())?;
    // The error names the checkpoint file that is missing or wrong.
    let model = LoadedModel::load(&dir, &crate::backend::device()?)?;
    let frames = match (&args.length, &args.seconds) {
        (Some(n), _) => n.single()?,
        (None, Some(s)) => frames_for_seconds(s.single()?)?,
        (None, None) => frames_for_seconds(DEFAULT_SECONDS)?.min(model.max_frames()),
    };
    if frames == 0 || frames > model.max_frames() {
        bail!(
            "length {frames} frames ({:.2} s) is outside 1..={} frames, the maximum of {} ({:.2} s at 20 fps)",
            frames as f64 / FPS as f64,
            model.max_frames(),
            dir.display(),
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
    let bar = ProgressBar::new(args.sampling.steps as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} denoising steps  {elapsed_precise}")
            .expect("static progress template"),
    );
    let motions = model.generate(&batch, frames, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    let mut motions = motions?;
    for m in &mut motions {
        clean_up_joints(&args, &mut m.joints);
    }
    write_motions(&args, &motions)
}

/// The foot-contact cleanup of every joint output, unless `--raw-joints`.
pub(super) fn clean_up_joints(args: &GenerateArgs, joints: &mut [[Vec3; JOINTS]]) {
    if !args.raw_joints {
        cleanup::clean_up(joints, &cleanup::CleanupConfig::default());
    }
}

/// Every `--out` of every motion (numbered `_<k>` when there are several), all or nothing.
fn write_motions(args: &GenerateArgs, motions: &[GeneratedMotion]) -> anyhow::Result<()> {
    let outputs: Vec<MotionOutput<'_>> = motions
        .iter()
        .map(|m| MotionOutput {
            joints: &m.joints,
            features: &m.features,
            caption: m.text.clone(),
            write_features: args.features,
        })
        .collect();
    let many = motions.len() > 1;
    let files: Vec<(PathBuf, &MotionOutput<'_>)> = outputs
        .iter()
        .enumerate()
        .flat_map(|(k, output)| {
            args.out.iter().map(move |out| {
                let path = if many { numbered(out, k) } else { out.clone() };
                (path, output)
            })
        })
        .collect();
    write_files(&files, None)?;
    for (path, output) in &files {
        println!(
            "wrote {} ({} frames, {:?})",
            path.display(),
            output.joints.len(),
            output.caption
        );
    }
    Ok(())
}

fn prompts(args: &GenerateArgs) -> anyhow::Result<Vec<String>> {
    let texts: Vec<String> = match (args.text.first(), &args.prompts) {
        (Some(t), _) => vec![t.clone()],
        (None, Some(path)) => read_caption_file(path)?,
        (None, None) => bail!("give --text \"...\" or --prompts FILE"),
    };
    if let Some(i) = texts.iter().position(|t| t.trim().is_empty()) {
        bail!(
            "caption {} is empty; describe the motion, e.g. --text \"a person walks forward\"",
            i + 1
        );
    }
    Ok(texts)
}

/// `--features` changes only `.npy` outputs: say so when there is none.
pub fn warn_features_without_npy(args: &GenerateArgs) {
    let npy = args
        .out
        .iter()
        .any(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")));
    if args.features && !npy {
        eprintln!("warning: --features applies to .npy outputs, and no --out is one: ignored");
    }
}

/// `--num-samples` and the motion count against the stated limits, before the model loads.
pub fn check_motion_count(captions: usize, samples: usize) -> anyhow::Result<()> {
    if !(1..=MAX_SAMPLES).contains(&samples) {
        bail!("--num-samples must be between 1 and {MAX_SAMPLES}, got {samples}");
    }
    let motions = captions.saturating_mul(samples);
    if motions > MAX_MOTIONS {
        bail!(
            "{captions} captions × {samples} samples = {motions} motions; one generate makes at most {MAX_MOTIONS} (split the prompts file)"
        );
    }
    Ok(())
}

fn numbered(path: &Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}_{k}.{ext}"))
}
