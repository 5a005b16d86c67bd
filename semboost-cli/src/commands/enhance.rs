//! `semboost enhance`: Semantic Enhancement (issue #3, paper §3.1) of one clip or a whole
//! dataset. The work is `semboost_enhance::enhance`; this module parses, reports and draws the
//! progress bar.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use semboost_enhance::dataset::{enhance_dataset, DatasetOptions, DatasetSummary, DescribeFrame};
use semboost_enhance::{
    enhance_caption, EnhanceConfig, Part, DEFAULT_MIN_RUN_FRAMES, DEFAULT_STEP,
};
use semboost_motion::io::motion_npy;

/// Append what the motion shows (trajectory, head, left forearm, …) to its caption.
#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["joints", "dataset"])))]
pub struct EnhanceArgs {
    /// One clip's joint positions, (T, 22, 3) .npy.
    #[arg(long, requires = "text")]
    pub joints: Option<PathBuf>,
    /// Its local joint rotations, (T, 22, 4) .npy (w, x, y, z; root in world frame); the head
    /// orientation is then exact instead of estimated from positions.
    #[arg(long, requires = "joints")]
    pub rotations: Option<PathBuf>,
    /// The caption to enhance (with --joints).
    #[arg(long, requires = "joints")]
    pub text: Option<String>,
    /// Print JSON: the enhanced caption and every part's status sequence (or the dataset summary).
    #[arg(long)]
    pub json: bool,
    /// A HumanML3D-layout dataset directory to enhance.
    #[arg(long, requires = "out", conflicts_with_all = ["joints", "text"])]
    pub dataset: Option<PathBuf>,
    /// Where to write the enhanced copy of --dataset (must not exist, or be empty).
    #[arg(long, requires = "dataset")]
    pub out: Option<PathBuf>,
    /// Parts to describe, comma-separated: trajectory, body_direction, head, left_hand,
    /// right_hand, left_forearm.
    #[arg(long, default_value = "trajectory,head,left_forearm")]
    pub parts: String,
    /// Also write 90°/180°/270° rotated copies of every clip with their own captions (with
    /// `--frame joints`).
    #[arg(long, requires = "dataset")]
    pub augment_rotations: bool,
    /// Which motion of a --dataset clip the statuses are read from: `joints` (new_joints as
    /// stored; the frame 269 features keep) or `features263` (the canonical motion of
    /// new_joint_vecs, facing +Z at frame 0: the frame a 263 model learns, so compass words
    /// match what it is shown; HumanML3D's own new_joints are already this motion).
    #[arg(long, value_enum, default_value_t = FrameArg::Joints, requires = "dataset")]
    pub frame: FrameArg,
    /// Frames per down-sampled status.
    #[arg(long, default_value_t = DEFAULT_STEP)]
    pub step: usize,
    /// Shortest status run (frames) kept; shorter runs are flicker.
    #[arg(long, default_value_t = DEFAULT_MIN_RUN_FRAMES)]
    pub min_run: usize,
    /// Neutral neck→head direction "x,y,z" (body frame: right, up, forward) for clips without
    /// rotations, or "auto" (with --dataset) to estimate it from the dataset. Default: the T2M
    /// rest skeleton's 0,0,1; SMPL-derived HumanML3D joints need their own (try auto).
    #[arg(long)]
    pub head_rest: Option<String>,
}

/// `--frame`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameArg {
    Joints,
    Features263,
}

impl From<FrameArg> for DescribeFrame {
    fn from(arg: FrameArg) -> Self {
        match arg {
            FrameArg::Joints => DescribeFrame::Joints,
            FrameArg::Features263 => DescribeFrame::Features263,
        }
    }
}

/// `--head-rest`: `None` for "auto", else the parsed direction.
fn parse_head_rest(text: &str) -> anyhow::Result<Option<[f32; 3]>> {
    if text == "auto" {
        return Ok(None);
    }
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--head-rest {text:?}: expected x,y,z or auto"))?;
    match values[..] {
        [x, y, z] => Ok(Some([x, y, z])),
        _ => bail!("--head-rest {text:?}: expected three numbers x,y,z or auto"),
    }
}

pub fn run(args: EnhanceArgs) -> anyhow::Result<()> {
    let head_rest = args.head_rest.as_deref().map(parse_head_rest).transpose()?;
    let mut config = EnhanceConfig {
        step: args.step,
        min_run_frames: args.min_run,
        parts: Part::parse_list(&args.parts).context("--parts")?,
        ..EnhanceConfig::default()
    };
    if let Some(Some(direction)) = head_rest {
        config.head_rest_direction = direction.into();
    }
    if matches!(head_rest, Some(None)) && args.dataset.is_none() {
        bail!("--head-rest auto needs --dataset (one clip is too little to estimate it from)");
    }
    config.validate().context("--head-rest / --step")?;
    match (&args.joints, &args.dataset, &args.out) {
        (Some(joints), _, _) => run_clip(&args, joints, config),
        (None, Some(dataset), Some(out)) => run_dataset(&args, dataset, out, config),
        _ => bail!("give --joints IN.npy --text \"...\" or --dataset DIR --out DIR2"),
    }
}

fn run_clip(args: &EnhanceArgs, joints_path: &Path, config: EnhanceConfig) -> anyhow::Result<()> {
    let text = args.text.as_deref().unwrap_or_default();
    if text.trim().is_empty() {
        bail!("--text is empty");
    }
    let joints = motion_npy::read_joints(joints_path)?;
    let rotations = args
        .rotations
        .as_deref()
        .map(motion_npy::read_rotations)
        .transpose()?;
    let (caption, description) = enhance_caption(text, &joints, rotations.as_deref(), &config)
        .with_context(|| joints_path.display().to_string())?;
    if args.json {
        let out = serde_json::json!({
            "original": text,
            "caption": caption,
            "description": description,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for warning in &description.warnings {
            eprintln!("warning: {warning}");
        }
        println!("{caption}");
    }
    Ok(())
}

fn run_dataset(
    args: &EnhanceArgs,
    dataset: &Path,
    out: &Path,
    config: EnhanceConfig,
) -> anyhow::Result<()> {
    let options = DatasetOptions {
        config,
        frame: args.frame.into(),
        augment_rotations: args.augment_rotations,
        estimate_head_rest: args.head_rest.as_deref() == Some("auto"),
    };
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} clips {elapsed_precise} eta {eta} {msg}",
        )
        .expect("static progress template"),
    );
    let summary = enhance_dataset(dataset, out, &options, |done, total, id| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(id.to_string());
    });
    bar.finish_and_clear();
    let summary = summary?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary, out);
    }
    Ok(())
}

fn print_summary(summary: &DatasetSummary, out: &Path) {
    println!("wrote {}", out.display());
    println!(
        "clips done: {} (+ {} rotated copies)",
        summary.clips, summary.rotated_copies
    );
    println!(
        "captions: {} enhanced, {} unchanged",
        summary.captions_enhanced, summary.captions_unchanged
    );
    for (part, words) in &summary.words_added {
        println!("words added, {part}: {words}");
    }
    for (reason, n) in &summary.skipped {
        println!("skipped ({n}×): {reason}");
    }
    for (note, n) in &summary.notes {
        println!("note ({n}×): {note}");
    }
    let [x, y, z] = summary.head_rest_direction;
    println!("head rest direction (positions-only heads): {x:.3},{y:.3},{z:.3}");
}
