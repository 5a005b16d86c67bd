//! `semboost import`: a released SemanticBoost or MDM checkpoint, its config file, its feature
//! statistics and the CLIP it was trained with, turned into a semboost checkpoint directory
//! (docs/design.md §Checkpoints) that `generate`, `eval` and `model-info` use exactly like one
//! `semboost train` wrote.
//!
//! Order of work (issue #16; docs/design.md §Errors and limits): every input is read and checked —
//! the config's keys ([`released_config`]), the statistics' widths and values, every tensor's
//! name and shape (missing and unused names listed together), the CLIP's widths against the
//! model's text projection — before the directory is written, into a temporary sibling renamed
//! into place at the end, so a failed import leaves nothing behind.
//!
//! The CLIP text tower is not copied into the checkpoint unless asked (`copy_clip`): the
//! checkpoint's `[text] weights` records the absolute path of the file given, as a trained
//! frozen-encoder checkpoint does. A SemanticBoost file that carries `clip_model.*` tensors
//! needs no CLIP file: those tensors are written into the checkpoint as `clip.safetensors`.

pub mod released_config;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::Device;
use semboost_model::import::{RawTensor, WeightMap};
use semboost_model::text::{ClipEncoder, TextEncoder};
use semboost_motion::dataset::FeatureStats;
use semboost_motion::io::npy;

pub use released_config::{
    read_released_config, ReleasedConfig, ReleasedFamily, SemanticBoostMode,
};

use crate::checkpoint::config::{ExperimentConfig, TextEncoderKind};
use crate::checkpoint::files::{
    write_bytes, write_stats, CheckpointMeta, CHECKPOINT_FILES, CONFIG_FILE, META_FILE,
};
use crate::checkpoint::model::TextDenoiser;
use crate::checkpoint::source::SourceSpec;
use crate::error::{DiffusionError, Result};
use crate::train::trainer::{write_dir_atomically, write_record, EMA_FILE};

/// Name under which CLIP tensors found inside a SemanticBoost checkpoint are written.
pub const EMBEDDED_CLIP_FILE: &str = "clip.safetensors";
/// Folder a copied CLIP file goes to.
pub const COPIED_CLIP_DIR: &str = "clip";
/// Prefix of the CLIP tensors the reference models keep inside their state dict.
const CLIP_PREFIX: &str = "clip_model.";
/// The text-projection weight whose input width is the model's text width.
const TEXT_PROJECTION: &str = "embed_text.weight";

/// What to import.
#[derive(Clone, Debug)]
pub struct ImportRequest {
    /// SemanticBoost (with its mode) or MDM.
    pub family: ReleasedFamily,
    /// The checkpoint: `.pth`/`.pt`/`.tar` (zip or legacy pickle) or `.safetensors`.
    pub weights: PathBuf,
    /// `sample_config.json` (SemanticBoost) or `args.json` (MDM).
    pub config: PathBuf,
    /// OpenAI `ViT-B-32.pt`, an OpenAI state dict or Hugging Face CLIP (file or folder);
    /// optional for SemanticBoost files carrying `clip_model.*`.
    pub clip: Option<PathBuf>,
    /// Copy the CLIP file into the checkpoint instead of referencing it.
    pub copy_clip: bool,
    /// `Mean.npy` / `Mean_smr.npy`.
    pub mean: PathBuf,
    /// `Std.npy` / `Std_smr.npy`.
    pub std: PathBuf,
    /// The checkpoint directory to write.
    pub out: PathBuf,
}

/// Where the imported checkpoint's CLIP lives.
#[derive(Clone, Debug, PartialEq)]
pub enum ClipPlacement {
    /// `[text] weights` names the file given, absolute.
    Referenced(PathBuf),
    /// Copied into the checkpoint under this relative path.
    Copied(PathBuf),
    /// Written from the checkpoint's own `clip_model.*` tensors (this many).
    FromCheckpoint(usize),
}

/// What an import did.
#[derive(Debug)]
pub struct ImportSummary {
    /// The written `config.toml`.
    pub config: ExperimentConfig,
    /// Denoiser tensors loaded.
    pub tensors: usize,
    /// Where the CLIP is.
    pub clip: ClipPlacement,
    /// Denoiser parameters.
    pub parameters: usize,
}

/// Imports `request` (on `device`, only to check that everything loads).
pub fn import_released(request: &ImportRequest, device: &Device) -> Result<ImportSummary> {
    check_output(request)?;
    let released = read_released_config(&request.config, request.family)?;
    let stats = read_stats(&request.mean, &request.std, released.features)?;
    let mut map =
        WeightMap::open(&request.weights).map_err(|e| model_error(e, &request.weights))?;
    let embedded_clip = take_prefixed(&mut map, CLIP_PREFIX);
    let text_dim = text_width(&map)?;
    let clip = clip_placement(request, &embedded_clip)?;
    let config = experiment_config(request, &released, text_dim, &clip)?;
    let clip_path = match &clip {
        ClipPlacement::Referenced(p) => Some(p.clone()),
        _ => request.clip.clone(),
    };
    if let Some(path) = &clip_path {
        check_clip(path, text_dim, &request.weights, device)?;
    }
    let tensors = map.tensors.len();
    let denoiser = config
        .resolved_model()
        .resolve()
        .map_err(|e| DiffusionError::checkpoint(&request.config, e))?
        .load_reference_map(map, device)
        .map_err(|e| model_error(e, &request.weights))?;
    if let Some(name) = semboost_model::finite_weights::non_finite_param(&denoiser) {
        return Err(DiffusionError::checkpoint(
            &request.weights,
            format!("a weight of `{name}` holds NaN or infinite values; nothing was written"),
        ));
    }
    let parameters = denoiser.num_params();
    let model = TextDenoiser {
        denoiser,
        text: None,
    };
    config.validate()?;
    let toml = config.to_toml()?;
    let meta = serde_json::to_vec_pretty(&CheckpointMeta::new(0, None, None))
        .map_err(|e| DiffusionError::checkpoint(&request.out, e))?;
    write_dir_atomically(&request.out, |tmp| {
        write_record(&tmp.join(EMA_FILE), model.into_record())?;
        write_bytes(&tmp.join(CONFIG_FILE), toml.as_bytes())?;
        write_bytes(&tmp.join(META_FILE), &meta)?;
        write_stats(tmp, &stats)?;
        place_clip(tmp, request, &clip, embedded_clip)?;
        if matches!(clip, ClipPlacement::FromCheckpoint(_)) {
            // Checked inside the temporary directory, so a bad one leaves nothing behind.
            check_clip(
                &tmp.join(EMBEDDED_CLIP_FILE),
                text_dim,
                &request.weights,
                device,
            )?;
        }
        Ok(())
    })?;
    Ok(ImportSummary {
        config,
        tensors,
        clip,
        parameters,
    })
}

/// A model error as a checkpoint error naming `weights` once (the model's format errors carry
/// the path themselves).
fn model_error(e: semboost_model::ModelError, weights: &Path) -> DiffusionError {
    match e {
        semboost_model::ModelError::KeyMismatch {
            path,
            missing,
            unknown,
        } => DiffusionError::checkpoint(
            &path,
            format!(
                "the weights do not fit this mode: {} missing ({}), {} unused ({})",
                missing.len(),
                preview(&missing),
                unknown.len(),
                preview(&unknown)
            ),
        ),
        semboost_model::ModelError::Format { path, message } => {
            DiffusionError::checkpoint(path, message)
        }
        other => DiffusionError::checkpoint(weights, other),
    }
}

/// The first names of a list (the whole list can run to hundreds).
fn preview(names: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut text = names
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        text.push_str(&format!(", … {} more", names.len() - SHOWN));
    }
    if text.is_empty() {
        text.push_str("none");
    }
    text
}

/// The output must be a new directory or an earlier semboost checkpoint (never a random
/// folder, which the atomic rename would replace), and its parent must exist.
/// Checks before any weight is read that `out` may receive the checkpoint: absent, or a
/// directory holding only checkpoint files (`semboost_motion::io::write_dir`'s rule), in a
/// folder that exists.
fn check_output(request: &ImportRequest) -> Result<()> {
    let out = request.out.as_path();
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(parent) = parent {
        if !parent.is_dir() {
            return Err(DiffusionError::checkpoint(
                parent,
                "the output's parent directory does not exist",
            ));
        }
    }
    let copied_clip = request
        .clip
        .as_deref()
        .filter(|_| request.copy_clip)
        .map(|clip| relative_copy(clip).to_string_lossy().replace('\\', "/"));
    let mut written = CHECKPOINT_FILES.to_vec();
    written.push(EMBEDDED_CLIP_FILE);
    written.extend(copied_clip.as_deref());
    Ok(semboost_motion::io::check_output_dir(out, &written)?)
}

fn read_stats(mean: &Path, std: &Path, width: usize) -> Result<FeatureStats> {
    let read = |path: &Path, what: &str| -> Result<Vec<f32>> {
        let array = npy::read_array(path).map_err(|e| DiffusionError::checkpoint(path, e))?;
        let values = array.data;
        if array.shape.iter().product::<usize>() != width || array.shape.len() > 2 {
            return Err(DiffusionError::checkpoint(
                path,
                format!(
                    "{what} of shape {:?}, expected ({width},): the model's feature width",
                    array.shape
                ),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(DiffusionError::checkpoint(
                path,
                format!("{what}[{i}] is not finite"),
            ));
        }
        Ok(values)
    };
    let stats = FeatureStats {
        mean: read(mean, "mean")?,
        std: read(std, "std")?,
    };
    if let Some(i) = stats.std.iter().position(|&s| s <= 0.0) {
        return Err(DiffusionError::checkpoint(
            std,
            format!(
                "std[{i}] = {} is not positive: denormalising would freeze that feature",
                stats.std[i]
            ),
        ));
    }
    Ok(stats)
}

/// Removes the tensors under `prefix`, returning them with the prefix stripped.
fn take_prefixed(map: &mut WeightMap, prefix: &str) -> BTreeMap<String, RawTensor> {
    let names: Vec<String> = map
        .tensors
        .keys()
        .filter(|k| k.starts_with(prefix))
        .cloned()
        .collect();
    names
        .into_iter()
        .filter_map(|k| {
            let t = map.tensors.remove(&k)?;
            Some((k[prefix.len()..].to_string(), t))
        })
        .collect()
}

/// The model's text width: the input width of `embed_text`.
fn text_width(map: &WeightMap) -> Result<usize> {
    match map.tensors.get(TEXT_PROJECTION) {
        Some(t) if t.shape.len() == 2 => Ok(t.shape[1]),
        Some(t) => Err(DiffusionError::checkpoint(
            &map.path,
            format!("`{TEXT_PROJECTION}` has shape {:?}, expected (D, text width)", t.shape),
        )),
        None => Err(DiffusionError::checkpoint(
            &map.path,
            format!(
                "no `{TEXT_PROJECTION}`: not a SemanticBoost or MDM state dict ({} tensors, e.g. {})",
                map.tensors.len(),
                preview(&map.tensors.keys().cloned().collect::<Vec<_>>())
            ),
        )),
    }
}

fn clip_placement(
    request: &ImportRequest,
    embedded: &BTreeMap<String, RawTensor>,
) -> Result<ClipPlacement> {
    match &request.clip {
        Some(path) if !path.exists() => Err(DiffusionError::checkpoint(
            path,
            "CLIP file not found (--clip: OpenAI's ViT-B-32.pt, a state dict or a Hugging Face CLIP folder)",
        )),
        Some(path) if request.copy_clip => {
            if !path.is_file() {
                return Err(DiffusionError::checkpoint(
                    path,
                    "only a single CLIP file can be copied into the checkpoint",
                ));
            }
            Ok(ClipPlacement::Copied(relative_copy(path)))
        }
        Some(path) => Ok(ClipPlacement::Referenced(released_config::absolute(path))),
        None if embedded.contains_key("token_embedding.weight") => {
            Ok(ClipPlacement::FromCheckpoint(embedded.len()))
        }
        None => Err(DiffusionError::checkpoint(
            &request.weights,
            "holds no clip_model.* tensors, so the CLIP it was trained with is needed: \
             pass --clip ViT-B-32.pt",
        )),
    }
}

fn relative_copy(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(PathBuf::from)
        .unwrap_or_else(|| "clip.pt".into());
    Path::new(COPIED_CLIP_DIR).join(name)
}

/// Loads the CLIP and checks its widths against the model's text projection.
fn check_clip(path: &Path, text_dim: usize, weights: &Path, device: &Device) -> Result<()> {
    let encoder = ClipEncoder::load(path, device)
        .map_err(|e| DiffusionError::checkpoint(path, format!("loading CLIP: {e}")))?;
    let (sentence, words) = (encoder.sentence_dim(), encoder.word_dim());
    if sentence != text_dim || words != text_dim {
        return Err(DiffusionError::checkpoint(
            path,
            format!(
                "CLIP gives {sentence}-wide sentence and {words}-wide word embeddings, but the \
                 model's text width is {text_dim} (`{TEXT_PROJECTION}` of {}): not the CLIP this \
                 model was trained with",
                weights.display()
            ),
        ));
    }
    Ok(())
}

fn place_clip(
    dir: &Path,
    request: &ImportRequest,
    clip: &ClipPlacement,
    embedded: BTreeMap<String, RawTensor>,
) -> Result<()> {
    match clip {
        ClipPlacement::Referenced(_) => Ok(()),
        ClipPlacement::Copied(relative) => {
            let source = request.clip.as_ref().expect("a copied CLIP has a source");
            let target = dir.join(relative);
            let io = |e| DiffusionError::checkpoint(&target, e);
            std::fs::create_dir_all(target.parent().expect("clip/ file")).map_err(io)?;
            std::fs::copy(source, &target).map_err(io)?;
            Ok(())
        }
        ClipPlacement::FromCheckpoint(_) => {
            write_safetensors(&dir.join(EMBEDDED_CLIP_FILE), &embedded)
        }
    }
}

fn write_safetensors(path: &Path, tensors: &BTreeMap<String, RawTensor>) -> Result<()> {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(name, t)| {
            let raw = t.data.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name.clone(), t.shape.clone(), raw)
        })
        .collect();
    let mut views = Vec::with_capacity(bytes.len());
    for (name, shape, raw) in &bytes {
        let view =
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), raw)
                .map_err(|e| DiffusionError::checkpoint(path, format!("tensor {name}: {e}")))?;
        views.push((name.clone(), view));
    }
    let data =
        safetensors::serialize(views, None).map_err(|e| DiffusionError::checkpoint(path, e))?;
    crate::checkpoint::files::write_bytes(path, &data)
}

/// The tables training would need (reference values: HumanML3D, the repos' defaults); only
/// `[model]`, `[text]`, `[diffusion]`, `[data] features` and `[source]` matter for sampling.
const IMPORTED_TEMPLATE: &str = r#"
[model]
arch = "mdm"

[text]
kind = "clip"
weights = "clip"
d_model = 512

[data]
dir = "HumanML3D"
max_motion_length = 196

[train]
batch_size = 64
max_steps = 1

[train.lr]
lr = 0.0001
cycle_steps = 1

[run]
out_dir = "runs/finetune"
checkpoint_every = 1000
"#;

fn experiment_config(
    request: &ImportRequest,
    released: &ReleasedConfig,
    text_dim: usize,
    clip: &ClipPlacement,
) -> Result<ExperimentConfig> {
    let mut config = ExperimentConfig::from_toml_str(IMPORTED_TEMPLATE, Path::new("import"))?;
    config.model = released.model.clone();
    config.model.text_dim = Some(text_dim);
    config.model.input_feats = Some(released.features);
    config.text.kind = TextEncoderKind::Clip;
    config.text.d_model = text_dim;
    config.text.weights = Some(match clip {
        ClipPlacement::Referenced(p) => p.clone(),
        ClipPlacement::Copied(p) => p.clone(),
        ClipPlacement::FromCheckpoint(_) => PathBuf::from(EMBEDDED_CLIP_FILE),
    });
    config.diffusion.steps = released.diffusion_steps;
    config.diffusion.schedule = released.schedule;
    config.data.features = released.features;
    config.data.max_motion_length = released.max_frames;
    config.train.cond_drop_prob = released.cond_mask_prob;
    let (repo, mode) = match request.family {
        ReleasedFamily::SemanticBoost(m) => ("blackgold3/SemanticBoost", m.name()),
        ReleasedFamily::Mdm => ("GuyTevet/motion-diffusion-model", "mdm"),
    };
    config.source = Some(SourceSpec {
        repo: repo.into(),
        mode: mode.into(),
        file: released_config::absolute(&request.weights),
        sha256: sha256_file(&request.weights)?,
        config: released_config::absolute(&request.config),
        clip: match clip {
            ClipPlacement::FromCheckpoint(n) => {
                format!("{n} clip_model.* tensors of the checkpoint")
            }
            _ => request
                .clip
                .as_ref()
                .map(|p| released_config::absolute(p).display().to_string())
                .unwrap_or_default(),
        },
        guidance: released.guidance,
    });
    Ok(config)
}

fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    let mut file = std::fs::File::open(path).map_err(|e| DiffusionError::checkpoint(path, e))?;
    let mut hasher = sha2::Sha256::new();
    std::io::copy(&mut file, &mut hasher).map_err(|e| DiffusionError::checkpoint(path, e))?;
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}
