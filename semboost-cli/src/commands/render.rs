//! `semboost render IN.npy|IN.bvh --out OUT.gif [--strip OUT.png]`: animated stick figure with a
//! ground grid, the root's trail and the caption as title; a keyframe strip PNG.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use semboost_motion::bvh::ImportOptions;
use semboost_motion::io::{check_outputs, OutputGroup, OutputSpec};

use super::motion_input::{dataset_caption, load_motion};
use semboost_render::{check_panels, render_gif, render_strip, RenderOptions};

/// Keyframes of a strip unless `--panels` says otherwise.
const DEFAULT_PANELS: usize = 5;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Motion: joints .npy (T, 22, 3), features .npy (T, 263 | 269) or a .bvh file.
    pub input: PathBuf,
    /// Animated GIF to write.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Keyframe strip PNG to write.
    #[arg(long)]
    pub strip: Option<PathBuf>,
    /// Playback rate of the GIF (frames per second; the motion's own rate is 20).
    #[arg(long, default_value_t = 20.0)]
    pub fps: f32,
    /// Side of the square GIF frame in pixels (strip panels are two thirds of it).
    #[arg(long, default_value_t = 480)]
    pub size: u32,
    /// Title text; default: the clip's first caption when IN lies in a HumanML3D-layout dataset.
    #[arg(long)]
    pub caption: Option<String>,
    /// Number of keyframes in the strip.
    #[arg(long, default_value_t = DEFAULT_PANELS)]
    pub panels: usize,
}

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    if args.out.is_none() && args.strip.is_none() {
        bail!("nothing to write: give --out OUT.gif and/or --strip OUT.png");
    }
    let mut outputs: Vec<OutputSpec<'_>> = Vec::new();
    outputs.extend(
        args.out
            .as_deref()
            .map(|p| OutputSpec::new(p, "--out", &["gif"])),
    );
    outputs.extend(
        args.strip
            .as_deref()
            .map(|p| OutputSpec::new(p, "--strip", &["png"])),
    );
    check_outputs(&outputs, &[args.input.as_path()])?;
    // Every flag is checked before the motion is read (the renderer checks them again).
    let options = RenderOptions {
        size: args.size,
        fps: args.fps,
        caption: args
            .caption
            .clone()
            .or_else(|| dataset_caption(&args.input)),
    };
    options.check()?;
    check_panels(args.panels)?;
    if args.strip.is_none() && args.panels != DEFAULT_PANELS {
        eprintln!("warning: --panels applies to --strip, which is not given: ignored");
    }
    let motion = load_motion(&args.input, &ImportOptions::default())?;
    let mut outputs = OutputGroup::new();
    if let Some(out) = &args.out {
        outputs.stage(out, |tmp| render_gif(&motion.joints, &options, tmp))?;
    }
    if let Some(strip) = &args.strip {
        outputs.stage(strip, |tmp| {
            render_strip(&motion.joints, &options, args.panels, tmp)
        })?;
    }
    outputs.commit()?;
    if let Some(out) = &args.out {
        println!(
            "wrote {} ({} frames, {} px)",
            out.display(),
            motion.joints.len(),
            args.size
        );
    }
    if let Some(strip) = &args.strip {
        println!(
            "wrote {} ({} keyframes)",
            strip.display(),
            args.panels.min(motion.joints.len())
        );
    }
    Ok(())
}
