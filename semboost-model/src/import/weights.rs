//! Raw checkpoint tensors read from safetensors or PyTorch `.pth/.pt` files (via burn-store's
//! PyTorch reader), with the container unwrapped: SemanticBoost stores its state dict under
//! `"ema"`, MDM under `"model"` / `"model_avg"` (EMA) or at the top level.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::store::pytorch_reader::{DType as TorchDType, PytorchReader};
use safetensors::{Dtype, SafeTensors};

use super::torchscript::{is_torchscript_archive, ArchiveDtype, TorchScriptArchive};
use crate::error::{ModelError, Result};

/// Container keys tried in order; the first present one holds the weights to load (EMA
/// weights before raw training weights, since sampling uses the EMA copy).
pub const CONTAINER_KEYS: [&str; 4] = ["ema", "model_avg", "model", "state_dict"];

/// One tensor: row-major float32 values and the reference (PyTorch) shape.
#[derive(Debug, Clone, PartialEq)]
pub struct RawTensor {
    /// Shape in the checkpoint's own layout.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: Vec<f32>,
}

/// All tensors of one checkpoint, by name, with the file they came from.
#[derive(Debug, Clone)]
pub struct WeightMap {
    /// Source file (named in every error).
    pub path: PathBuf,
    /// Tensors by checkpoint name (container prefix removed).
    pub tensors: BTreeMap<String, RawTensor>,
}

impl WeightMap {
    /// Reads a checkpoint, choosing the reader by extension (`.safetensors`, else PyTorch).
    pub fn open(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let tensors = if ext.eq_ignore_ascii_case("safetensors") {
            read_safetensors(path)?
        } else {
            read_pytorch(path)?
        };
        let tensors = unwrap_container(tensors);
        if tensors.is_empty() {
            return Err(format_error(
                path,
                "holds no float tensors: expected a state dict (or one under `ema`, \
                 `model_avg`, `model` or `state_dict`)",
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            tensors,
        })
    }

    /// Builds a map from in-memory tensors (used by tests and converters).
    pub fn from_tensors(path: impl Into<PathBuf>, tensors: BTreeMap<String, RawTensor>) -> Self {
        Self {
            path: path.into(),
            tensors: unwrap_container(tensors),
        }
    }

    fn format_error(&self, message: String) -> ModelError {
        ModelError::Format {
            path: self.path.clone(),
            message,
        }
    }

    /// Splits every packed `*in_proj_weight` / `*in_proj_bias` into `wq/wk/wv` thirds and renames
    /// `out_proj` → `wo`, as SemanticBoost's `load_model_wo_clip` does.
    pub fn unpack_attention(&mut self) -> Result<()> {
        let packed: Vec<String> = self
            .tensors
            .keys()
            .filter(|k| k.ends_with("in_proj_weight") || k.ends_with("in_proj_bias"))
            .cloned()
            .collect();
        for key in packed {
            let raw = self.tensors.remove(&key).expect("key listed above");
            let (stem, suffix) = match key.strip_suffix("in_proj_weight") {
                Some(stem) => (stem.to_string(), "weight"),
                None => (key.trim_end_matches("in_proj_bias").to_string(), "bias"),
            };
            if element_count(&raw.shape) != Some(raw.data.len()) {
                return Err(self.format_error(format!(
                    "`{key}` of shape {:?} holds {} values",
                    raw.shape,
                    raw.data.len()
                )));
            }
            if raw.shape.is_empty() || !raw.shape[0].is_multiple_of(3) {
                return Err(self.format_error(format!(
                    "`{key}` of shape {:?} cannot be split into q/k/v thirds",
                    raw.shape
                )));
            }
            let rows = raw.shape[0] / 3;
            let row_len: usize = raw.shape[1..].iter().product();
            for (i, name) in ["wq", "wk", "wv"].iter().enumerate() {
                let mut shape = raw.shape.clone();
                shape[0] = rows;
                let data = raw.data[i * rows * row_len..(i + 1) * rows * row_len].to_vec();
                self.tensors
                    .insert(format!("{stem}{name}.{suffix}"), RawTensor { shape, data });
            }
        }
        let renamed: Vec<String> = self
            .tensors
            .keys()
            .filter(|k| k.contains("out_proj."))
            .cloned()
            .collect();
        for key in renamed {
            let raw = self.tensors.remove(&key).expect("key listed above");
            self.tensors.insert(key.replace("out_proj.", "wo."), raw);
        }
        Ok(())
    }
}

/// Keeps only the first container present (`ema.`, `model_avg.`, ...) and strips its prefix.
fn unwrap_container(tensors: BTreeMap<String, RawTensor>) -> BTreeMap<String, RawTensor> {
    for key in CONTAINER_KEYS {
        let prefix = format!("{key}.");
        if tensors.keys().any(|k| k.starts_with(&prefix)) {
            return tensors
                .into_iter()
                .filter_map(|(k, v)| k.strip_prefix(&prefix).map(|s| (s.to_string(), v)))
                .collect();
        }
    }
    tensors
}

fn io_error(path: &Path, source: std::io::Error) -> ModelError {
    ModelError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn format_error(path: &Path, message: impl Into<String>) -> ModelError {
    ModelError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads every tensor of a safetensors file as float32.
pub fn read_safetensors(path: &Path) -> Result<BTreeMap<String, RawTensor>> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    let file = SafeTensors::deserialize(&bytes)
        .map_err(|e| format_error(path, format!("not a safetensors file: {e}")))?;
    let mut out = BTreeMap::new();
    for (name, view) in file.tensors() {
        let data = match view.dtype() {
            Dtype::F32 => decode(view.data(), 4, |b| {
                f32::from_le_bytes(b.try_into().unwrap())
            }),
            Dtype::F64 => decode(view.data(), 8, |b| {
                f64::from_le_bytes(b.try_into().unwrap()) as f32
            }),
            Dtype::F16 => decode(view.data(), 2, |b| {
                f16_to_f32(u16::from_le_bytes(b.try_into().unwrap()))
            }),
            Dtype::BF16 => decode(view.data(), 2, |b| {
                f32::from_bits((u16::from_le_bytes(b.try_into().unwrap()) as u32) << 16)
            }),
            // Integer tensors (step counters etc.) are not weights; skip them.
            _ => continue,
        };
        out.insert(
            name,
            RawTensor {
                shape: view.shape().to_vec(),
                data,
            },
        );
    }
    Ok(out)
}

/// Reads every float tensor of a PyTorch checkpoint (nested dicts flatten to dotted names),
/// a `torch.save` file or a TorchScript archive.
pub fn read_pytorch(path: &Path) -> Result<BTreeMap<String, RawTensor>> {
    if !path.is_file() {
        return Err(io_error(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    if is_torchscript_archive(path) {
        return read_torchscript(path);
    }
    let reader = PytorchReader::new(path)
        .map_err(|e| format_error(path, format!("not a readable PyTorch checkpoint: {e}")))?;
    let mut out = BTreeMap::new();
    for (name, tensor) in reader.into_tensors() {
        let decode_with: fn(&[u8]) -> f32 = match tensor.dtype() {
            TorchDType::F32 => |b| f32::from_ne_bytes(b.try_into().unwrap()),
            TorchDType::F64 => |b| f64::from_ne_bytes(b.try_into().unwrap()) as f32,
            TorchDType::F16 => |b| f16_to_f32(u16::from_ne_bytes(b.try_into().unwrap())),
            TorchDType::BF16 => {
                |b| f32::from_bits((u16::from_ne_bytes(b.try_into().unwrap()) as u32) << 16)
            }
            _ => continue,
        };
        let width = tensor.dtype().size();
        let shape = tensor.shape().to_vec();
        let bytes = tensor.read().map_err(|e| io_error(path, e))?;
        let data = decode(&bytes, width, decode_with);
        if element_count(&shape) != Some(data.len()) {
            return Err(format_error(
                path,
                format!(
                    "tensor `{name}` of shape {shape:?} has {} values in the file",
                    data.len()
                ),
            ));
        }
        out.insert(name, RawTensor { shape, data });
    }
    Ok(out)
}

/// Every float tensor of a TorchScript archive by its state-dict name.
fn read_torchscript(path: &Path) -> Result<BTreeMap<String, RawTensor>> {
    let archive = TorchScriptArchive::open(path).map_err(|e| format_error(path, e.message))?;
    let mut out = BTreeMap::new();
    for (name, tensor) in &archive.tensors {
        let decode_with: fn(&[u8]) -> f32 = match tensor.dtype {
            ArchiveDtype::F32 => |b| f32::from_le_bytes(b.try_into().unwrap()),
            ArchiveDtype::F64 => |b| f64::from_le_bytes(b.try_into().unwrap()) as f32,
            ArchiveDtype::F16 => |b| f16_to_f32(u16::from_le_bytes(b.try_into().unwrap())),
            ArchiveDtype::Bf16 => {
                |b| f32::from_bits((u16::from_le_bytes(b.try_into().unwrap()) as u32) << 16)
            }
            ArchiveDtype::Other(_) => continue,
        };
        let bytes = archive
            .read(name)
            .map_err(|e| format_error(path, e.message))?;
        out.insert(
            name.clone(),
            RawTensor {
                shape: tensor.shape.clone(),
                data: decode(&bytes, tensor.dtype.size(), decode_with),
            },
        );
    }
    Ok(out)
}

/// Elements of a tensor of `shape`; `None` on overflow.
fn element_count(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d))
}

fn decode(bytes: &[u8], width: usize, f: impl Fn(&[u8]) -> f32) -> Vec<f32> {
    bytes.chunks_exact(width).map(f).collect()
}

/// IEEE half → single.
fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = match (exp, frac) {
        (0, 0) => sign,
        (0, _) => {
            // Subnormal: value = frac · 2^-24.
            let v = frac as f32 * f32::from_bits(0x3380_0000);
            return if sign != 0 { -v } else { v };
        }
        (0x1f, _) => sign | 0x7f80_0000 | (frac << 13),
        _ => sign | ((exp + 112) << 23) | (frac << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(shape: Vec<usize>, data: Vec<f32>) -> RawTensor {
        RawTensor { shape, data }
    }

    #[test]
    fn ema_container_wins_and_is_stripped() {
        let mut t = BTreeMap::new();
        t.insert("ema.a.weight".to_string(), raw(vec![1], vec![1.0]));
        t.insert("model.a.weight".to_string(), raw(vec![1], vec![2.0]));
        let map = WeightMap::from_tensors("x", t);
        assert_eq!(map.tensors.keys().collect::<Vec<_>>(), vec!["a.weight"]);
        assert_eq!(map.tensors["a.weight"].data, vec![1.0]);
    }

    #[test]
    fn packed_in_proj_splits_into_thirds() {
        let mut t = BTreeMap::new();
        let data: Vec<f32> = (0..12).map(|v| v as f32).collect();
        t.insert("l.self_attn.in_proj_weight".into(), raw(vec![6, 2], data));
        t.insert(
            "l.self_attn.out_proj.weight".into(),
            raw(vec![2, 2], vec![0.0; 4]),
        );
        let mut map = WeightMap::from_tensors("x", t);
        map.unpack_attention().unwrap();
        assert_eq!(
            map.tensors["l.self_attn.wk.weight"].data,
            vec![4.0, 5.0, 6.0, 7.0]
        );
        assert_eq!(map.tensors["l.self_attn.wk.weight"].shape, vec![2, 2]);
        assert!(map.tensors.contains_key("l.self_attn.wo.weight"));
    }

    /// A packed tensor whose values do not fill its shape is an error naming it, not a slice
    /// panic while splitting it.
    #[test]
    fn packed_in_proj_shorter_than_its_shape_is_an_error() {
        let mut t = BTreeMap::new();
        t.insert("l.in_proj_weight".into(), raw(vec![6, 2], vec![0.0; 5]));
        let err = WeightMap::from_tensors("x.pt", t)
            .unpack_attention()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            ModelError::Format {
                path: "x.pt".into(),
                message: "`l.in_proj_weight` of shape [6, 2] holds 5 values".into(),
            }
            .to_string()
        );
        assert_eq!(element_count(&[usize::MAX, 2]), None);
    }

    #[test]
    fn half_floats_decode() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x0000), 0.0);
    }
}
