//! `semboost synth --out DIR --clips N --seed S [--mix full|demo|everyday]`: the procedural
//! text–motion dataset in the HumanML3D layout (issue #4), in the mix of the shipped models'
//! training sets when asked (issue #22).

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use semboost_synth::{write_dataset_mix, Mix, SynthConfig};

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output directory: new or empty (a dataset is never written over existing files).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of clips.
    #[arg(long, default_value_t = 1000)]
    pub clips: usize,
    /// Random seed: the same seed gives the same dataset, file for file.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (0 = four per core; writing is bound by file syncs).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Print the statistics summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Program distribution: full (HumanML3D-like, up to 199 frames), demo or everyday (the
    /// shipped models' mixes), or compass (everyday with multi-leg paths and the left forearm's
    /// statuses, issue #37); all but full keep every clip within --window frames.
    #[arg(long, value_enum, default_value_t = MixArg::Full)]
    pub mix: MixArg,
    /// Longest clip of the demo and everyday mixes (frames; the model's window).
    #[arg(long, default_value_t = 120)]
    pub window: usize,
}

/// `--mix` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MixArg {
    Full,
    Demo,
    Everyday,
    Compass,
}

impl MixArg {
    fn mix(self, window: usize) -> Mix {
        match self {
            MixArg::Full => Mix::Full,
            MixArg::Demo => Mix::Demo { max_frames: window },
            MixArg::Everyday => Mix::Everyday { max_frames: window },
            MixArg::Compass => Mix::Compass { max_frames: window },
        }
    }
}

pub fn run(args: SynthArgs) -> anyhow::Result<()> {
    let mix = args.mix.mix(args.window);
    mix.check()
        .map_err(|e| anyhow::anyhow!("--window {}: {e}", args.window))?;
    let config = SynthConfig {
        clips: args.clips,
        seed: args.seed,
        threads: args.threads,
    };
    // Ctrl-C: workers finish the clip they are writing, then stop.
    let cancel = super::interrupt::ctrl_c_flag();
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(args.clips as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} clips {elapsed_precise} eta {eta}")
            .expect("static progress template"),
    );
    let start = Instant::now();
    let stats = write_dataset_mix(
        &args.out,
        &config,
        mix,
        &|done| bar.set_position(done as u64),
        &cancel,
    );
    bar.finish_and_clear();
    let stats = stats?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
        return Ok(());
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "wrote {}: {} clips, {} captions, {} frames ({:.2} h), {:.1} s ({:.0} clips/s)",
        args.out.display(),
        stats.clips,
        stats.captions,
        stats.frames,
        stats.hours,
        secs,
        stats.clips as f64 / secs.max(1e-9)
    );
    println!(
        "frames per clip: mean {:.1}, min {}, max {}; vocabulary {} words",
        stats.mean_frames, stats.min_frames, stats.max_frames, stats.vocabulary
    );
    println!(
        "splits: train {}, val {}, test {}",
        stats.train, stats.val, stats.test
    );
    let actions: Vec<String> = stats
        .action_clips
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!("clips per action: {}", actions.join(", "));
    println!("summary: {}", args.out.join("synth_stats.json").display());
    Ok(())
}
