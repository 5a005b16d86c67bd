//! `semboost generate` with several captions — `--text "A.|B.|C." --length "120|100|120"` (or
//! `--seconds "6|5|6"`, or one `--text` per caption) — makes ONE continuous motion through
//! DoubleTake ([`semboost_diffusion::long_motion`]: handshake 20, blend 10 frames by default,
//! as SemanticBoost's `mdm/sample.py`). This module only parses, validates and writes; the
//! algorithm is the library's.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::str::FromStr;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use semboost_diffusion::checkpoint::LoadedModel;
use semboost_diffusion::generate::frames_for_seconds;
use semboost_diffusion::long_motion::{LongMotion, DEFAULT_BLEND, DEFAULT_HANDSHAKE};
use semboost_diffusion::{DoubleTake, LongPlan};
use semboost_enhance::skeleton::FPS;
use serde_json::json;

use super::generate::GenerateArgs;
use super::motion_output::{output_kind, write_all, MotionOutput};

/// Default segment length when neither --length nor --seconds is given (as `generate`: 6 s,
/// capped by the window).
const DEFAULT_SECONDS: f64 = 6.0;

/// The long-motion flags of `generate`.
#[derive(Args, Debug, Clone)]
pub struct LongMotionArgs {
    /// Long motions: frames neighbouring segments share (DoubleTake handshake) [default: 20].
    #[arg(long)]
    pub handshake: Option<usize>,
    /// Long motions: frames refined on each side of a handshake in the second take [default: 10].
    #[arg(long)]
    pub blend: Option<usize>,
    /// Long motions: a JSON report (segments, seams, parameters) to PATH, or to stdout.
    #[arg(long, num_args = 0..=1, value_name = "PATH")]
    pub json: Option<Option<PathBuf>>,
}

impl LongMotionArgs {
    fn any(&self) -> bool {
        self.handshake.is_some() || self.blend.is_some() || self.json.is_some()
    }
}

/// The `|`-separated values of `s`; `what` names a value in the error.
fn split_values<T: FromStr>(s: &str, what: &str) -> Result<Vec<T>, String> {
    s.split('|')
        .map(|v| v.trim().parse().map_err(|_| format!("{v:?} is not {what}")))
        .collect()
}

/// `--length 120` or `--length "120|100|120"` (frames; checked once the captions are known).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameList(pub Vec<i64>);

impl FromStr for FrameList {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        split_values(s, "a whole number of frames").map(Self)
    }
}

/// `--seconds 6` or `--seconds "6|5|6"`.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondsList(pub Vec<f64>);

impl FromStr for SecondsList {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        split_values(s, "a number of seconds").map(Self)
    }
}

impl FrameList {
    /// The one length of a single-caption run (0 is left to the caller's range check).
    pub fn single(&self) -> anyhow::Result<usize> {
        match self.0.as_slice() {
            [n] if *n >= 0 => Ok(*n as usize),
            [n] => bail!("--length {n} is negative; give a number of frames ≥ 1"),
            many => bail!("--length has {} values for 1 caption", many.len()),
        }
    }
}

impl SecondsList {
    /// The one duration of a single-caption run.
    pub fn single(&self) -> anyhow::Result<f64> {
        match self.0.as_slice() {
            [s] => Ok(*s),
            many => bail!("--seconds has {} values for 1 caption", many.len()),
        }
    }
}

/// The captions of a long motion, or `None` for the single-caption path: a `--text` with `|`,
/// or `--text` given more than once (each without `|`).
pub fn long_captions(args: &GenerateArgs) -> anyhow::Result<Option<Vec<String>>> {
    let split: Vec<String> = match args.text.as_slice() {
        [] => return Ok(None),
        [one] if !one.contains('|') => return Ok(None),
        [one] => one.split('|').map(|s| s.trim().to_string()).collect(),
        many => {
            if many.iter().any(|t| t.contains('|')) {
                bail!("give the captions either as one --text \"A.|B.\" or as repeated --text without '|', not both");
            }
            many.iter().map(|s| s.trim().to_string()).collect()
        }
    };
    if let Some(i) = split.iter().position(|t| t.is_empty()) {
        bail!(
            "caption {} of {} is empty; describe each segment, e.g. --text \"a person walks forward.|a person turns left.\"",
            i + 1,
            split.len()
        );
    }
    Ok(Some(split))
}

/// Errors if a long-motion flag is given to a single-caption run.
pub fn check_single(args: &GenerateArgs) -> anyhow::Result<()> {
    if args.long.any() {
        bail!("--handshake, --blend and --json apply to long motions (several captions, e.g. --text \"A.|B.\")");
    }
    Ok(())
}

/// Frames of each segment from --length / --seconds (validated against the captions).
fn segment_frames(
    args: &GenerateArgs,
    captions: usize,
    window: usize,
) -> anyhow::Result<Vec<usize>> {
    let values: Vec<f64> = match (&args.length, &args.seconds) {
        (Some(l), _) => l.0.iter().map(|v| *v as f64).collect(),
        (None, Some(s)) => s.0.clone(),
        (None, None) => {
            let frames = frames_for_seconds(DEFAULT_SECONDS)?.min(window);
            return Ok(vec![frames; captions]);
        }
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
    for out in &args.out {
        output_kind(out)?;
    }
    let report_path = args.long.json.clone().flatten();
    if let Some(path) = &report_path {
        semboost_enhance::io::check_output_path(path)?;
    }
    if args.num_samples != 1 {
        bail!("--num-samples applies to single captions; run a long motion again with another --seed for another sample");
    }
    args.sampling.check()?;
    super::generate::warn_features_without_npy(args);
    let dir = crate::shipped_model::checkpoint_or_default(args.checkpoint.as_deref())?;
    let model = LoadedModel::load(&dir, &crate::backend::device()?)?;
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
    let bar = ProgressBar::new(args.sampling.steps as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} denoising steps (both takes)  {elapsed_precise}",
        )
        .expect("static progress template"),
    );
    let long = model.generate_long(&segments, double_take, &sampler, &mut |p| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        ControlFlow::Continue(())
    });
    bar.finish_and_clear();
    let mut long = long?;
    super::generate::clean_up_joints(args, &mut long.motion.joints);
    let report = report_json(&long, &plan, args, &dir)?;
    let output = MotionOutput {
        joints: &long.motion.joints,
        features: &long.motion.features,
        caption: caption(&long),
        write_features: args.features,
    };
    write_all(
        &args.out,
        &output,
        report_path.as_deref().map(|p| (p, report.as_str())),
    )?;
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
