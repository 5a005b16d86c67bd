//! `semboost generate` with several captions — `--text "A.|B.|C." --length "120|100|120"` (or
//! `--seconds "6|5|6"`, or one `--text` per caption) — makes ONE continuous motion through
//! DoubleTake ([`semboost_diffusion::long_motion`]: handshake 20, blend 10 frames by default,
//! as SemanticBoost's `mdm/sample.py`). This module only parses, validates and writes; the
//! algorithm is the library's.

use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::{bail, Context};
use semboost_diffusion::long_motion::{LongMotion, DEFAULT_BLEND, DEFAULT_HANDSHAKE};
use semboost_diffusion::pipeline::frames_for_seconds;
use semboost_diffusion::sampling::default_frames;
use semboost_diffusion::{DoubleTake, LongPlan};
use semboost_motion::skeleton::FPS;
use semboost_render::{check_motion_outputs, write_motion_files, MotionFile};
use serde_json::json;

use super::generate_args::{warn_features_without_npy, GenerateArgs};
use super::progress::steps_bar;

/// Frames of each segment from --length / --seconds (validated against the captions).
fn segment_frames(
    args: &GenerateArgs,
    captions: usize,
    window: usize,
) -> anyhow::Result<Vec<usize>> {
    let values: Vec<f64> = match (&args.length, &args.seconds) {
        (Some(l), _) => l.0.iter().map(|v| *v as f64).collect(),
        (None, Some(s)) => s.0.clone(),
        (None, None) => return Ok(vec![default_frames(window); captions]),
    };
    let flag = if args.length.is_some() {
        "--length"
    } else {
        "--seconds"
    };
    if values.len() != captions {
        bail!(
            "{flag} has {} values but there are {captions} captions; give one per caption, e.g. {flag} \"{}\"",
            values.len(),
            vec![if args.length.is_some() { "120" } else { "6" }; captions].join("|")
        );
    }
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if v.is_nan() || v <= 0.0 {
                bail!(
                    "{flag}: segment {} has length {v}; each must be positive",
                    i + 1
                );
            }
            Ok(if args.length.is_some() {
                v as usize
            } else {
                frames_for_seconds(v)?
            })
        })
        .collect()
}

/// Runs a long-motion `generate`.
pub fn run(args: &GenerateArgs, captions: Vec<String>) -> anyhow::Result<()> {
    let report_path = args.long.json.clone().flatten();
    let inputs: Vec<&std::path::Path> = args.prompts.as_deref().into_iter().collect();
    check_motion_outputs(&args.out, 1, report_path.as_deref(), &inputs)?;
    if args.num_samples != 1 {
        bail!("--num-samples applies to single captions; run a long motion again with another --seed for another sample");
    }
    args.sampling.check()?;
    warn_features_without_npy(args);
    let model = args.load_model()?;
    let dir = model.dir.clone();
    let lengths = segment_frames(args, captions.len(), model.max_frames())?;
    let double_take = DoubleTake {
        handshake: args.long.handshake.unwrap_or(DEFAULT_HANDSHAKE),
        blend: args.long.blend.unwrap_or(DEFAULT_BLEND),
    };
    // Every limit before any sampling; the library checks again.
    let plan = LongPlan::new(&lengths, double_take, model.max_frames()).with_context(|| {
        format!(
            "checkpoint {} (window {} frames)",
            dir.display(),
            model.max_frames()
        )
    })?;
    let sampler = args.sampling.config(&model);
    let segments: Vec<(&str, usize)> = captions.iter().map(String::as_str).zip(lengths).collect();
    let bar = steps_bar(args.sampling.steps, "denoising steps (both takes)");
    let long = model.generate_long(&segments, double_take, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    let long = long?;
    let report = report_json(&long, &plan, args, &dir)?;
    let title = caption(&long);
    let file = MotionFile::new(&long.motion.joints, &long.motion.features, &title)
        .npy_features(args.features);
    let files: Vec<(PathBuf, MotionFile<'_>)> =
        args.out.iter().map(|out| (out.clone(), file)).collect();
    write_motion_files(&files, report_path.as_deref().map(|p| (p, report.as_str())))?;
    if args.long.json == Some(None) {
        println!("{report}");
        return Ok(());
    }
    for out in args.out.iter().chain(&report_path) {
        println!(
            "wrote {} ({} frames, {} segments)",
            out.display(),
            long.motion.joints.len(),
            long.segments.len()
        );
    }
    Ok(())
}

/// The GIF / strip title: each caption with its frames, e.g. `0-120 A. | 100-200 B.`.
fn caption(long: &LongMotion) -> String {
    long.segments
        .iter()
        .map(|s| format!("{}-{} {}", s.start, s.end, s.text))
        .collect::<Vec<_>>()
        .join(" | ")
}

fn report_json(
    long: &LongMotion,
    plan: &LongPlan,
    args: &GenerateArgs,
    checkpoint: &std::path::Path,
) -> anyhow::Result<String> {
    let frames = long.motion.joints.len();
    let value = json!({
        "checkpoint": checkpoint.display().to_string(),
        "frames": frames,
        "seconds": frames as f32 / FPS,
        "fps": FPS,
        "handshake": long.double_take.handshake,
        "blend": long.double_take.blend,
        "second_take_context": long.double_take.context(plan.window),
        "window": plan.window,
        "steps": args.sampling.steps,
        "seed": args.sampling.seed,
        "guidance": args.sampling.guidance,
        "segments": long.segments,
        "seams": long.seams.iter().map(|r| [r.start, r.end]).collect::<Vec<_>>(),
        "second_take_kept": long.second_take_kept,
        "outputs": args.out.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    Ok(serde_json::to_string_pretty(&value)?)
}
