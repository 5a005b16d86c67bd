//! Reading pretrained weights by checkpoint name, with every tensor's presence and shape
//! checked before it reaches a module.
//!
//! Sources: safetensors files (Hugging Face) and PyTorch pickles (`torch.save` state dicts,
//! through burn-store's reader). f32, f16 and bf16 tensors are read as f32.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use burn::module::Param;
use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear};
use burn::store::pytorch_reader::{self, PytorchReader};
use burn::tensor::{Device, Tensor, TensorData};
use safetensors::tensor::{Dtype, Metadata};
use safetensors::SafeTensors;

use super::TextError;
use crate::import::torchscript::{is_torchscript_archive, ArchiveDtype, TorchScriptArchive};

/// The element types a weight file may store.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Element {
    F32,
    F16,
    Bf16,
}

/// Where one tensor's bytes live.
enum Storage {
    /// Byte range inside the safetensors buffer.
    Slice(std::ops::Range<usize>),
    /// A PyTorch tensor read on demand.
    Pytorch(pytorch_reader::Tensor),
    /// A TorchScript archive's tensor, read on demand by name.
    Archive(std::rc::Rc<TorchScriptArchive>, String),
}

struct Entry {
    element: Element,
    shape: Vec<usize>,
    storage: Storage,
}

/// A weight file opened for name-checked reads.
pub struct WeightFile {
    path: PathBuf,
    bytes: Vec<u8>,
    entries: HashMap<String, Entry>,
}

impl WeightFile {
    /// Opens a `.safetensors` file, or a PyTorch `.pt`/`.pth`/`.bin` pickle.
    pub fn open(path: &Path) -> Result<Self, TextError> {
        let is_safetensors = path.extension().is_some_and(|e| e == "safetensors");
        if is_safetensors {
            Self::open_safetensors(path)
        } else {
            Self::open_pytorch(path)
        }
    }

    fn open_safetensors(path: &Path) -> Result<Self, TextError> {
        let bytes = std::fs::read(path).map_err(|e| TextError::io(path, e))?;
        let (header_len, metadata): (usize, Metadata) = SafeTensors::read_metadata(&bytes)
            .map_err(|e| TextError::bad_weights(path, format!("not a safetensors file: {e}")))?;
        let data_start = 8 + header_len;
        let mut entries = HashMap::new();
        for (name, info) in metadata.tensors() {
            let Some(element) = safetensors_element(info.dtype) else {
                continue;
            };
            let (begin, end) = info.data_offsets;
            let storage = Storage::Slice(data_start + begin..data_start + end);
            entries.insert(
                name,
                Entry {
                    element,
                    shape: info.shape.clone(),
                    storage,
                },
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            entries,
        })
    }

    fn open_pytorch(path: &Path) -> Result<Self, TextError> {
        if !path.exists() {
            return Err(TextError::not_found(path));
        }
        if is_torchscript_archive(path) {
            return Self::open_torchscript(path);
        }
        let reader = PytorchReader::new(path).map_err(|e| {
            TextError::bad_weights(path, format!("not a readable PyTorch file: {e}"))
        })?;
        let mut entries = HashMap::new();
        for (name, tensor) in reader.into_tensors() {
            let element = match tensor.dtype() {
                pytorch_reader::DType::F32 => Element::F32,
                pytorch_reader::DType::F16 => Element::F16,
                pytorch_reader::DType::BF16 => Element::Bf16,
                _ => continue,
            };
            let shape = tensor.shape().to_vec();
            entries.insert(
                name,
                Entry {
                    element,
                    shape,
                    storage: Storage::Pytorch(tensor),
                },
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes: Vec::new(),
            entries,
        })
    }

    /// OpenAI's `ViT-B-32.pt` form: a TorchScript archive, tensors named as
    /// `torch.jit.load(f).state_dict()` names them.
    fn open_torchscript(path: &Path) -> Result<Self, TextError> {
        let archive =
            TorchScriptArchive::open(path).map_err(|e| TextError::bad_weights(path, e.message))?;
        let archive = std::rc::Rc::new(archive);
        let mut entries = HashMap::new();
        for (name, tensor) in &archive.tensors {
            let element = match tensor.dtype {
                ArchiveDtype::F32 => Element::F32,
                ArchiveDtype::F16 => Element::F16,
                ArchiveDtype::Bf16 => Element::Bf16,
                _ => continue,
            };
            let storage = Storage::Archive(archive.clone(), name.clone());
            entries.insert(
                name.clone(),
                Entry {
                    element,
                    shape: tensor.shape.clone(),
                    storage,
                },
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes: Vec::new(),
            entries,
        })
    }

    /// The file this was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The names of its floating-point tensors, in no particular order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.keys().map(String::as_str)
    }

    /// Whether a floating-point tensor of this name exists.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.contains_key(name)
    }

    /// Shape of a tensor, if present.
    pub fn shape(&self, name: &str) -> Option<&[usize]> {
        self.entries.get(name).map(|e| e.shape.as_slice())
    }

    /// Reads a tensor as f32 after checking its shape.
    pub fn read(&self, name: &str, expected: &[usize]) -> Result<Vec<f32>, TextError> {
        let entry = self
            .entries
            .get(name)
            .ok_or_else(|| TextError::MissingTensor {
                path: self.path.clone(),
                name: name.to_string(),
            })?;
        if entry.shape != expected {
            return Err(TextError::ShapeMismatch {
                path: self.path.clone(),
                name: name.to_string(),
                found: entry.shape.clone(),
                expected: expected.to_vec(),
            });
        }
        let owned;
        let raw: &[u8] = match &entry.storage {
            Storage::Slice(range) => &self.bytes[range.clone()],
            Storage::Pytorch(tensor) => {
                owned = tensor.read().map_err(|e| TextError::io(&self.path, e))?;
                &owned
            }
            Storage::Archive(archive, name) => {
                owned = archive
                    .read(name)
                    .map_err(|e| TextError::bad_weights(&self.path, e.message))?;
                &owned
            }
        };
        Ok(decode(raw, entry.element))
    }
}

fn safetensors_element(dtype: Dtype) -> Option<Element> {
    match dtype {
        Dtype::F32 => Some(Element::F32),
        Dtype::F16 => Some(Element::F16),
        Dtype::BF16 => Some(Element::Bf16),
        _ => None,
    }
}

fn decode(raw: &[u8], element: Element) -> Vec<f32> {
    match element {
        Element::F32 => raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        Element::F16 => raw
            .chunks_exact(2)
            .map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])))
            .collect(),
        Element::Bf16 => raw
            .chunks_exact(2)
            .map(|b| f32::from_bits(u32::from(u16::from_le_bytes([b[0], b[1]])) << 16))
            .collect(),
    }
}

/// IEEE half → single, including subnormals, infinities and NaN.
fn f16_to_f32(h: u16) -> f32 {
    let sign = u32::from(h >> 15) << 31;
    let exponent = u32::from((h >> 10) & 0x1f);
    let mantissa = u32::from(h & 0x3ff);
    let bits = match (exponent, mantissa) {
        (0, 0) => sign,
        (0, m) => {
            // Subnormal: renormalise the mantissa.
            let shift = m.leading_zeros() - 21;
            let m = (m << shift) & 0x3ff;
            sign | ((127 - 15 + 1 - shift) << 23) | (m << 13)
        }
        (0x1f, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

/// Builds burn modules from a [`WeightFile`] on one device.
pub struct Loader<'a> {
    /// The file.
    pub file: &'a WeightFile,
    /// Where the tensors go.
    pub device: &'a Device,
}

impl Loader<'_> {
    /// A tensor of the given shape.
    pub fn tensor<const D: usize>(
        &self,
        name: &str,
        shape: [usize; D],
    ) -> Result<Tensor<D>, TextError> {
        let values = self.file.read(name, &shape)?;
        Ok(Tensor::from_data(
            TensorData::new(values, shape),
            self.device,
        ))
    }

    /// A PyTorch `nn.Linear` stored as `weight (out, in)` and `bias (out)`; burn keeps
    /// `(in, out)`, hence the transpose.
    pub fn linear(
        &self,
        prefix: &str,
        d_in: usize,
        d_out: usize,
        bias: bool,
    ) -> Result<Linear, TextError> {
        let weight = self.tensor(&format!("{prefix}.weight"), [d_out, d_in])?;
        let bias = if bias {
            Some(self.tensor(&format!("{prefix}.bias"), [d_out])?)
        } else {
            None
        };
        Ok(linear_from_torch(weight, bias))
    }

    /// A PyTorch `nn.LayerNorm` (`weight`, `bias`).
    pub fn layer_norm(
        &self,
        prefix: &str,
        dim: usize,
        epsilon: f64,
    ) -> Result<LayerNorm, TextError> {
        let mut norm = LayerNormConfig::new(dim)
            .with_epsilon(epsilon)
            .init(self.device);
        norm.gamma = Param::from_tensor(self.tensor(&format!("{prefix}.weight"), [dim])?);
        norm.beta = Some(Param::from_tensor(
            self.tensor(&format!("{prefix}.bias"), [dim])?,
        ));
        Ok(norm)
    }

    /// An embedding table stored under `name` as `(rows, dim)`.
    pub fn embedding(&self, name: &str, rows: usize, dim: usize) -> Result<Embedding, TextError> {
        let mut embedding = EmbeddingConfig::new(rows, dim).init(self.device);
        embedding.weight = Param::from_tensor(self.tensor(name, [rows, dim])?);
        Ok(embedding)
    }
}

/// A burn [`Linear`] from a PyTorch-layout weight `(out, in)` and optional bias `(out)`.
pub fn linear_from_torch(weight: Tensor<2>, bias: Option<Tensor<1>>) -> Linear {
    Linear {
        weight: Param::from_tensor(weight.transpose()),
        bias: bias.map(Param::from_tensor),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_precision_decodes_exactly() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 5.960_464_5e-8);
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
