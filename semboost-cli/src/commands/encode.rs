//! `semboost encode`: captions → sentence embeddings (N, Ds) as float32 .npy, optionally the
//! per-token embeddings (N, K, Dw) and their mask (N, K).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use burn::tensor::Device;
use clap::{Args, ValueEnum};
use semboost_diffusion::checkpoint::CONFIG_FILE;
use semboost_diffusion::LoadedModel;
use semboost_model::text::{
    read_caption_file, validate_captions, ClipEncoder, EncodedText, LearnedEncoder, MiniLmEncoder,
    TextEncoder, MINILM_DEFAULT_TOKENS,
};
use semboost_motion::io::npy::write_f32;
use semboost_motion::io::{check_outputs, OutputGroup, OutputSpec};

/// Which text encoder to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EncoderKind {
    /// all-MiniLM-L6-v2 (384-d); weights from scripts/fetch-minilm.sh.
    Minilm,
    /// CLIP ViT-B/32 text tower (512-d); model.safetensors (Hugging Face) or ViT-B-32.pt.
    Clip,
    /// The learned encoder of a semboost checkpoint directory (config.toml + ema.bpk, e.g.
    /// models/demo), or a directory with tokenizer.json + text_encoder.*.
    Learned,
}

#[derive(Args, Debug)]
pub struct EncodeArgs {
    /// Encoder to run.
    #[arg(long, value_enum)]
    pub text_encoder: EncoderKind,
    /// Weight directory. MiniLM defaults to $SEMBOOST_MINILM_DIR, else ~/.cache/semboost-minilm.
    #[arg(long)]
    pub text_weights: Option<PathBuf>,
    /// A caption (repeat for a batch).
    #[arg(long = "text")]
    pub texts: Vec<String>,
    /// A UTF-8 file with one caption per line (added after the --text captions).
    #[arg(long)]
    pub text_file: Option<PathBuf>,
    /// Output sentence embeddings, .npy float32 (N, Ds).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the per-token embeddings, .npy float32 (N, K, Dw).
    #[arg(long)]
    pub words: Option<PathBuf>,
    /// Also write the valid-token mask, .npy float32 (N, K), 1 at real tokens.
    #[arg(long)]
    pub word_mask: Option<PathBuf>,
    /// MiniLM token rows K (at most 512).
    #[arg(long, default_value_t = MINILM_DEFAULT_TOKENS)]
    pub max_tokens: usize,
    /// Print a JSON summary instead of a sentence.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: EncodeArgs) -> anyhow::Result<()> {
    let mut texts = args.texts.clone();
    if let Some(file) = &args.text_file {
        texts.extend(read_caption_file(file)?);
    }
    if texts.is_empty() {
        bail!("no captions: give --text or --text-file");
    }
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    validate_captions(&refs)?;
    let mut outputs = vec![OutputSpec::new(&args.out, "--out", &["npy"])];
    outputs.extend(
        args.words
            .as_deref()
            .map(|p| OutputSpec::new(p, "--words", &["npy"])),
    );
    outputs.extend(
        args.word_mask
            .as_deref()
            .map(|p| OutputSpec::new(p, "--word-mask", &["npy"])),
    );
    check_outputs(
        &outputs,
        &args.text_file.as_deref().into_iter().collect::<Vec<_>>(),
    )?;
    if args.text_encoder != EncoderKind::Minilm && args.max_tokens != MINILM_DEFAULT_TOKENS {
        bail!(
            "--max-tokens applies to --text-encoder minilm only (the others have a fixed context)"
        );
    }
    let device = crate::backend::device()?;
    let (name, encoded) = encode(&args, &refs, &device)?;
    for warning in &encoded.warnings {
        eprintln!("warning: {warning}");
    }
    let condition = encoded.condition;
    let [n, ds] = condition.sentence.dims();
    let [_, k, dw] = condition.words.dims();
    let sentence = floats(condition.sentence.into_data())?;
    let mut outputs = OutputGroup::new();
    outputs.stage(&args.out, |tmp| write_f32(tmp, &[n, ds], &sentence))?;
    if let Some(path) = &args.words {
        let words = floats(condition.words.into_data())?;
        outputs.stage(path, |tmp| write_f32(tmp, &[n, k, dw], &words))?;
    }
    if let Some(path) = &args.word_mask {
        let mask = condition
            .word_mask
            .into_data()
            .try_into_vec_as::<bool>()
            .map_err(data_error)?;
        let mask: Vec<f32> = mask
            .into_iter()
            .map(|m| if m { 1.0 } else { 0.0 })
            .collect();
        outputs.stage(path, |tmp| write_f32(tmp, &[n, k], &mask))?;
    }
    outputs.commit()?;
    report(&args, name, [n, ds, k, dw], encoded.warnings.len());
    Ok(())
}

fn floats(data: burn::tensor::TensorData) -> anyhow::Result<Vec<f32>> {
    data.convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(data_error)
}

/// Encodes with the chosen encoder. `learned` takes either a directory with `tokenizer.json` +
/// `text_encoder.*` or a semboost checkpoint directory (`config.toml` + `ema.bpk`, where `train`
/// keeps the learned encoder), such as the shipped model's.
fn encode(
    args: &EncodeArgs,
    texts: &[&str],
    device: &Device,
) -> anyhow::Result<(&'static str, EncodedText)> {
    if args.text_encoder == EncoderKind::Learned {
        let dir = args
            .text_weights
            .as_deref()
            .context("--text-encoder learned needs --text-weights DIR (a checkpoint directory)")?;
        if dir.join(CONFIG_FILE).is_file() && !dir.join("text_encoder.json").is_file() {
            let model = LoadedModel::load(dir, device)?;
            let warnings = model.caption_warnings(texts)?;
            let condition = model.encode_texts(texts)?;
            return Ok((
                "learned",
                EncodedText {
                    condition,
                    warnings,
                },
            ));
        }
    }
    let encoder = load_encoder(args, device)?;
    let encoded = encoder.encode(texts)?;
    Ok((encoder.name(), encoded))
}

fn load_encoder(args: &EncodeArgs, device: &Device) -> anyhow::Result<Box<dyn TextEncoder>> {
    let weights = |what: &str| -> anyhow::Result<&Path> {
        args.text_weights
            .as_deref()
            .with_context(|| format!("--text-encoder {what} needs --text-weights DIR"))
    };
    Ok(match args.text_encoder {
        EncoderKind::Minilm => {
            let dir = match &args.text_weights {
                Some(dir) => dir.clone(),
                None => default_minilm_dir()?,
            };
            Box::new(
                MiniLmEncoder::load(&dir, args.max_tokens, device).with_context(|| {
                    format!(
                        "loading MiniLM from {} (fetch it with scripts/fetch-minilm.sh)",
                        dir.display()
                    )
                })?,
            )
        }
        EncoderKind::Clip => Box::new(ClipEncoder::load(weights("clip")?, device)?),
        EncoderKind::Learned => Box::new(LearnedEncoder::load(weights("learned")?, device)?),
    })
}

fn default_minilm_dir() -> anyhow::Result<PathBuf> {
    if let Some(dir) = std::env::var_os("SEMBOOST_MINILM_DIR") {
        return Ok(PathBuf::from(dir));
    }
    let home = std::env::var_os("HOME").context("--text-weights not given and $HOME is not set")?;
    Ok(Path::new(&home).join(".cache/semboost-minilm"))
}

fn data_error(e: impl std::fmt::Debug) -> anyhow::Error {
    anyhow::anyhow!("encoder output could not be read back: {e:?}")
}

fn report(args: &EncodeArgs, encoder: &str, [n, ds, k, dw]: [usize; 4], truncated: usize) {
    if args.json {
        let summary = serde_json::json!({
            "encoder": encoder,
            "captions": n,
            "sentence": {"path": args.out, "shape": [n, ds]},
            "words": args.words.as_ref().map(|p| serde_json::json!({"path": p, "shape": [n, k, dw]})),
            "word_mask": args.word_mask.as_ref().map(|p| serde_json::json!({"path": p, "shape": [n, k]})),
            "truncated": truncated,
        });
        println!("{summary}");
    } else {
        println!("wrote {} ({n} x {ds}) with {encoder}", args.out.display());
        if let Some(path) = &args.words {
            println!("wrote {} ({n} x {k} x {dw})", path.display());
        }
        if let Some(path) = &args.word_mask {
            println!("wrote {} ({n} x {k})", path.display());
        }
    }
}
