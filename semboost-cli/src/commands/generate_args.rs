//! The flags of `semboost generate` — one caption or several (a long motion), lengths, the
//! sampler, outputs — and the checks that need no model.

use std::path::PathBuf;
use std::str::FromStr;

use anyhow::bail;
use clap::Args;
use semboost_diffusion::LoadedModel;
use semboost_model::text::read_caption_file;
use semboost_motion::limits::{MAX_MOTIONS, MAX_SAMPLES};

use super::sampling_args::SamplingArgs;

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
    /// feet, floor; semboost_motion::cleanup).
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
    #[command(flatten)]
    pub control: ControlArgs,
}

/// Spatial control of `generate` (one caption at a time, no long motions).
#[derive(Args, Debug, Clone, Default)]
pub struct ControlArgs {
    /// Pelvis trajectory .npy in the world, metres: (T, 2) x/z or (T, 3) x/y/z; NaN rows are
    /// free, so sparse waypoints are a trajectory with few rows set. T sets the length unless
    /// --length or --seconds does.
    #[arg(long, conflicts_with = "control")]
    pub trajectory: Option<PathBuf>,
    /// Joint targets .npy (T, 22, 3) in the world, metres, NaN = free (OmniControl's hint):
    /// any joint at any frame.
    #[arg(long)]
    pub control: Option<PathBuf>,
}

impl ControlArgs {
    /// The targets file, if any.
    pub fn file(&self) -> Option<&std::path::Path> {
        self.trajectory.as_deref().or(self.control.as_deref())
    }
}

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
    pub(super) fn any(&self) -> bool {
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

pub(super) fn prompts(args: &GenerateArgs) -> anyhow::Result<Vec<String>> {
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

impl GenerateArgs {
    /// The checkpoint `--checkpoint` names (else `$SEMBOOST_MODEL_DIR`, else the shipped model),
    /// with the foot-contact cleanup off for `--raw-joints`. The error names the checkpoint file
    /// that is missing or wrong.
    pub fn load_model(&self) -> anyhow::Result<LoadedModel> {
        let dir = semboost_diffusion::pipeline::checkpoint_or_default(self.checkpoint.as_deref())?;
        let mut model = LoadedModel::load(&dir, &crate::backend::device()?)?;
        if self.raw_joints {
            model.cleanup = None;
        }
        Ok(model)
    }
}
