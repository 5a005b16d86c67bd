//! `semboost import semanticboost|mdm …`: a released checkpoint (with its config file, feature
//! statistics and CLIP) → a semboost checkpoint directory for `generate`, `eval` and
//! `model-info`. The work is `semboost_diffusion::checkpoint::import`; this only parses flags.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use semboost_diffusion::checkpoint::import::{
    import_released, ClipPlacement, ImportRequest, ReleasedFamily, SemanticBoostMode,
};

/// Arguments of `semboost import`.
#[derive(Args, Debug)]
pub struct ImportArgs {
    #[command(subcommand)]
    pub source: ImportSource,
}

/// Which repository's release.
#[derive(Subcommand, Debug)]
pub enum ImportSource {
    /// blackgold3/SemanticBoost: weights/*.pth + mdm/sample_config.json + mdm/dataset/{Mean,Std}_smr.npy.
    Semanticboost {
        /// Predictor mode the weights were trained in (mdm/sample.py).
        #[arg(long, value_enum)]
        mode: ModeArg,
        #[command(flatten)]
        files: ImportFiles,
    },
    /// GuyTevet/motion-diffusion-model: model*.pt + args.json + HumanML3D Mean.npy/Std.npy.
    Mdm {
        #[command(flatten)]
        files: ImportFiles,
    },
}

/// SemanticBoost's `Predictor` modes.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ModeArg {
    /// weights/refined_decoder_norm.pth
    Camd,
    /// the rotation-augmented camd weights
    CamdAugment,
    /// weights/llama_decoder_norm.pth (the repo default)
    Ncamd,
    /// the rotation-augmented ncamd weights
    NcamdAugment,
}

/// The files every import reads and the directory it writes.
#[derive(Args, Debug)]
pub struct ImportFiles {
    /// Released checkpoint (.pth/.pt/.tar zip pickle, legacy pickle, or .safetensors).
    #[arg(long)]
    pub weights: PathBuf,
    /// sample_config.json (SemanticBoost) or args.json (MDM).
    #[arg(long)]
    pub config: PathBuf,
    /// CLIP the model was trained with: OpenAI's ViT-B-32.pt (TorchScript), an OpenAI state
    /// dict, or Hugging Face CLIP (file or folder). SemanticBoost files carrying clip_model.*
    /// tensors need none.
    #[arg(long)]
    pub clip: Option<PathBuf>,
    /// Copy the CLIP file into the checkpoint (default: the checkpoint references it by
    /// absolute path).
    #[arg(long, requires = "clip")]
    pub copy_clip: bool,
    /// Feature means (Mean_smr.npy for SemanticBoost, Mean.npy for MDM).
    #[arg(long)]
    pub mean: PathBuf,
    /// Feature standard deviations.
    #[arg(long)]
    pub std: PathBuf,
    /// Checkpoint directory to write (new, or an earlier semboost checkpoint to replace).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: ImportArgs) -> anyhow::Result<()> {
    let (family, files) = match args.source {
        ImportSource::Semanticboost { mode, files } => {
            let mode = match mode {
                ModeArg::Camd => SemanticBoostMode::Camd,
                ModeArg::CamdAugment => SemanticBoostMode::CamdAugment,
                ModeArg::Ncamd => SemanticBoostMode::Ncamd,
                ModeArg::NcamdAugment => SemanticBoostMode::NcamdAugment,
            };
            (ReleasedFamily::SemanticBoost(mode), files)
        }
        ImportSource::Mdm { files } => (ReleasedFamily::Mdm, files),
    };
    let request = ImportRequest {
        family,
        weights: files.weights,
        config: files.config,
        clip: files.clip,
        copy_clip: files.copy_clip,
        mean: files.mean,
        std: files.std,
        out: files.out,
    };
    let device = crate::backend::device()?;
    let summary = import_released(&request, &device)?;
    let clip = match &summary.clip {
        ClipPlacement::Referenced(p) => format!("CLIP referenced at {}", p.display()),
        ClipPlacement::Copied(p) => format!("CLIP copied to {}", request.out.join(p).display()),
        ClipPlacement::FromCheckpoint(n) => {
            format!("CLIP written from the checkpoint's {n} clip_model.* tensors")
        }
    };
    println!(
        "wrote {} ({:?}, {} features, {} tensors, {:.1} M parameters; {clip})",
        request.out.display(),
        summary.config.model.arch,
        summary.config.data.features,
        summary.tensors,
        summary.parameters as f64 / 1e6
    );
    Ok(())
}
