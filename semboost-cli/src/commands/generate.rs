//! `semboost generate --text "..." --out PATH`: text → motion with a trained checkpoint (the
//! shipped demo model by default). Output by extension: `.npy` joints (T, 22, 3) (or raw
//! features with `--features`), `.bvh`, `.gif` (animated stick figure), `.png` (keyframe strip).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::generate::{frames_for_seconds, GeneratedMotion};
use semboost_diffusion::{Respacing, SamplerConfig, SamplerKind};
use semboost_enhance::bvh::{bvh_from_features, write_bvh_file, ExportUnits};
use semboost_enhance::io::npy;
use semboost_enhance::skeleton::FPS;

use super::long_motion::{self, FrameList, LongMotionArgs, SecondsList};
use crate::render::{render_gif, render_strip, RenderOptions};

/// Default length when neither --length nor --seconds is given (MDM's demo: 6 s at 20 fps,
/// capped by the model's window).
const DEFAULT_SECONDS: f64 = 6.0;
/// Side of a GIF frame / strip panel.
const RENDER_SIZE: u32 = 320;
/// Panels of a keyframe strip.
const STRIP_PANELS: usize = 8;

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
    /// Denoising steps (respaced from the model's T).
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Reverse process.
    #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
    pub sampler: SamplerArg,
    /// DDIM η (0 = deterministic given the seed's x_T).
    #[arg(long, default_value_t = 0.0)]
    pub eta: f64,
    /// Classifier-free guidance scale (1 = conditional model alone).
    #[arg(long, default_value_t = 2.5)]
    pub guidance: f32,
    /// Seed of the initial noise and of every sampling step.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Samples per caption.
    #[arg(long, default_value_t = 1)]
    pub num_samples: usize,
    /// Write raw (denormalised) features instead of joints to .npy outputs.
    #[arg(long)]
    pub features: bool,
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
    if args.num_samples == 0 {
        bail!("--num-samples must be at least 1");
    }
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
    let sampler = SamplerConfig {
        kind: match args.sampler {
            SamplerArg::Ddim => SamplerKind::Ddim,
            SamplerArg::Ddpm => SamplerKind::Ddpm,
        },
        eta: args.eta,
        respacing: if args.steps == model.config.diffusion.steps {
            Respacing::Full
        } else {
            Respacing::Steps(args.steps)
        },
        guidance_scale: (args.guidance != 1.0).then_some(args.guidance),
        clip_denoised: false,
        seed: args.seed,
    };
    let batch: Vec<&str> = texts
        .iter()
        .flat_map(|t| std::iter::repeat_n(t.as_str(), args.num_samples))
        .collect();
    let bar = ProgressBar::new(args.steps as u64);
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
    let motions = motions?;
    let many = motions.len() > 1;
    for (k, motion) in motions.iter().enumerate() {
        for out in &args.out {
            let path = if many { numbered(out, k) } else { out.clone() };
            write_output(&path, motion, args.features)?;
            println!(
                "wrote {} ({} frames, {:?})",
                path.display(),
                motion.joints.len(),
                motion.text
            );
        }
    }
    Ok(())
}

fn prompts(args: &GenerateArgs) -> anyhow::Result<Vec<String>> {
    let texts: Vec<String> = match (args.text.first(), &args.prompts) {
        (Some(t), _) => vec![t.clone()],
        (None, Some(path)) => std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(str::to_string)
            .collect(),
        (None, None) => bail!("give --text \"...\" or --prompts FILE"),
    };
    if texts.is_empty() {
        bail!("no caption to generate from (the prompts file has no non-blank line)");
    }
    if let Some(i) = texts.iter().position(|t| t.trim().is_empty()) {
        bail!(
            "caption {} is empty; describe the motion, e.g. --text \"a person walks forward\"",
            i + 1
        );
    }
    Ok(texts)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum OutputKind {
    Npy,
    Bvh,
    Gif,
    Png,
}

fn output_kind(path: &Path) -> anyhow::Result<OutputKind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    Ok(match ext.as_deref() {
        Some("npy") => OutputKind::Npy,
        Some("bvh") => OutputKind::Bvh,
        Some("gif") => OutputKind::Gif,
        Some("png") => OutputKind::Png,
        _ => bail!(
            "{}: unknown output format (use .npy, .bvh, .gif or .png)",
            path.display()
        ),
    })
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

fn write_output(path: &Path, motion: &GeneratedMotion, features: bool) -> anyhow::Result<()> {
    match output_kind(path)? {
        OutputKind::Npy if features => npy::write_features(path, &motion.features)?,
        OutputKind::Npy => npy::write_joints(path, &motion.joints)?,
        OutputKind::Bvh => {
            // 269-wide models carry their own joint rotations; 263 gets a fit to the joints.
            let bvh = bvh_from_features(&motion.features, FPS, ExportUnits::Centimetres)?;
            write_bvh_file(path, &bvh)?;
        }
        OutputKind::Gif | OutputKind::Png => {
            let options = RenderOptions {
                size: RENDER_SIZE,
                fps: FPS,
                caption: Some(motion.text.clone()),
            };
            if output_kind(path)? == OutputKind::Gif {
                render_gif(&motion.joints, &options, path)?;
            } else {
                render_strip(&motion.joints, &options, STRIP_PANELS, path)?;
            }
        }
    }
    Ok(())
}
