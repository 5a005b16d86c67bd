//! Named float32 tensors read from a weight file, and the builders that turn them into burn
//! layers under the reference's PyTorch state_dict names.
//!
//! Sources: the reference JSON fixtures (`{name: {shape, data}}`) and PyTorch checkpoints
//! (`torch.save` files such as `text_mot_match/model/finest.tar`, read with burn-store's
//! pickle reader). Every tensor is checked for its name and shape, and [`TensorMap::finish`]
//! rejects leftovers, so an unknown checkpoint layout is an error rather than a silent
//! partial load.

use super::EvaluatorError;
use burn::module::Param;
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig, PaddingConfig1d};
use burn::store::pytorch_reader::{DType, PytorchReader, Tensor as PtTensor};
use burn::tensor::{Device, Tensor, TensorData};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// One tensor: shape and row-major float32 values.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedTensor {
    /// Extents, outermost first.
    pub shape: Vec<usize>,
    /// Row-major values.
    pub data: Vec<f32>,
}

/// Tensors by name, consumed as modules are built.
#[derive(Clone, Debug)]
pub struct TensorMap {
    source: String,
    tensors: BTreeMap<String, NamedTensor>,
}

fn flatten_json(v: &Value, out: &mut Vec<f32>) -> bool {
    match v {
        Value::Array(items) => items.iter().all(|item| flatten_json(item, out)),
        Value::Number(n) => n.as_f64().map(|x| out.push(x as f32)).is_some(),
        _ => false,
    }
}

impl TensorMap {
    /// Wraps already-read tensors; `source` names them in errors.
    pub fn new(source: impl Into<String>, tensors: BTreeMap<String, NamedTensor>) -> Self {
        Self {
            source: source.into(),
            tensors,
        }
    }

    /// Reads `{name: {"shape": [...], "data": nested}}`, the reference fixtures' layout.
    pub fn from_json(source: impl Into<String>, value: &Value) -> Result<Self, EvaluatorError> {
        let source = source.into();
        let object = value
            .as_object()
            .ok_or_else(|| EvaluatorError::malformed(&source, "expected an object of tensors"))?;
        let mut tensors = BTreeMap::new();
        for (name, entry) in object {
            let bad =
                || EvaluatorError::malformed(&source, format!("tensor `{name}` is malformed"));
            let shape: Vec<usize> = entry["shape"]
                .as_array()
                .ok_or_else(bad)?
                .iter()
                .map(|d| d.as_u64().map(|d| d as usize))
                .collect::<Option<_>>()
                .ok_or_else(bad)?;
            let mut data = Vec::new();
            if !flatten_json(&entry["data"], &mut data)
                || data.len() != shape.iter().product::<usize>()
            {
                return Err(bad());
            }
            tensors.insert(name.clone(), NamedTensor { shape, data });
        }
        Ok(Self { source, tensors })
    }

    /// Reads the state_dict stored under `top_level_key` of a PyTorch checkpoint.
    pub fn from_pytorch(path: &Path, top_level_key: &str) -> Result<Self, EvaluatorError> {
        let [map] = Self::from_pytorch_keys(path, [top_level_key])?;
        Ok(map)
    }

    /// Reads the state_dicts stored under `keys` of one `torch.save`d dict (zip or pre-1.6
    /// legacy format), parsing the file once. Entries under other keys (optimizer states,
    /// `epoch`) are ignored; a key that holds no tensor is an error naming the keys that do.
    pub fn from_pytorch_keys<const N: usize>(
        path: &Path,
        keys: [&str; N],
    ) -> Result<[Self; N], EvaluatorError> {
        let file = path.display().to_string();
        if !path.is_file() {
            return Err(EvaluatorError::Missing {
                path: path.to_path_buf(),
                what: "a PyTorch checkpoint",
            });
        }
        let reader = PytorchReader::new(path).map_err(|e| {
            EvaluatorError::malformed(&file, format!("not a readable torch.save file: {e}"))
        })?;
        let tensors = reader.into_tensors();
        if tensors.is_empty() {
            return Err(EvaluatorError::malformed(
                &file,
                format!("the pickle holds no tensors (expected the state dicts {keys:?})"),
            ));
        }
        let present: BTreeSet<&str> = tensors
            .keys()
            .map(|name| name.split('.').next().unwrap_or(name))
            .collect();
        if let Some(key) = keys.iter().find(|k| !present.contains(*k)) {
            return Err(EvaluatorError::malformed(
                &file,
                format!("no state dict under key `{key}` (tensors found under {present:?})"),
            ));
        }
        // Only the wanted state dicts are read: the trainer's optimizer states are as large.
        let mut maps = keys.map(|_| BTreeMap::new());
        for (name, tensor) in &tensors {
            let Some((key, rest)) = name.split_once('.') else {
                continue;
            };
            if let Some(i) = keys.iter().position(|k| *k == key) {
                let source = format!("{file} [{name}]");
                maps[i].insert(rest.to_string(), read_f32(tensor, &source)?);
            }
        }
        let mut maps = maps.into_iter();
        let maps = keys.map(|key| Self {
            source: format!("{file} [{key}]"),
            tensors: maps.next().unwrap_or_default(),
        });
        Ok(maps)
    }

    /// Where the tensors came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Shape of `name`, if present (used to infer layer sizes).
    pub fn shape(&self, name: &str) -> Option<&[usize]> {
        self.tensors.get(name).map(|t| t.shape.as_slice())
    }

    /// Shape of `name` or a missing-tensor error.
    pub fn require_shape(&self, name: &str) -> Result<&[usize], EvaluatorError> {
        self.shape(name)
            .ok_or_else(|| EvaluatorError::MissingTensor {
                source_name: self.source.clone(),
                name: name.to_string(),
            })
    }

    /// Removes and returns `name`, checking its shape.
    pub fn take(&mut self, name: &str, expected: &[usize]) -> Result<NamedTensor, EvaluatorError> {
        let tensor = self
            .tensors
            .remove(name)
            .ok_or_else(|| EvaluatorError::MissingTensor {
                source_name: self.source.clone(),
                name: name.to_string(),
            })?;
        if tensor.shape != expected {
            return Err(EvaluatorError::TensorShape {
                source_name: self.source.clone(),
                name: name.to_string(),
                got: tensor.shape,
                expected: expected.to_vec(),
            });
        }
        Ok(tensor)
    }

    /// A parameter of rank `D` from `name`.
    pub fn param<const D: usize>(
        &mut self,
        name: &str,
        shape: [usize; D],
        device: &Device,
    ) -> Result<Param<Tensor<D>>, EvaluatorError> {
        let t = self.take(name, &shape)?;
        Ok(Param::from_tensor(Tensor::from_data(
            TensorData::new(t.data, shape),
            device,
        )))
    }

    /// `nn.Linear` at `prefix` (PyTorch weight `(out, in)`, transposed to burn's `(in, out)`).
    pub fn linear(
        &mut self,
        prefix: &str,
        d_in: usize,
        d_out: usize,
        device: &Device,
    ) -> Result<Linear, EvaluatorError> {
        let weight: Param<Tensor<2>> =
            self.param(&format!("{prefix}.weight"), [d_out, d_in], device)?;
        let bias = self.param(&format!("{prefix}.bias"), [d_out], device)?;
        let mut linear = LinearConfig::new(d_in, d_out).init(device);
        linear.weight = Param::from_tensor(weight.val().transpose());
        linear.bias = Some(bias);
        Ok(linear)
    }

    /// `nn.Conv1d(in, out, kernel, stride, padding)` at `prefix`.
    #[allow(clippy::too_many_arguments)]
    pub fn conv1d(
        &mut self,
        prefix: &str,
        channels_in: usize,
        channels_out: usize,
        kernel: usize,
        stride: usize,
        padding: usize,
        device: &Device,
    ) -> Result<Conv1d, EvaluatorError> {
        let weight = self.param(
            &format!("{prefix}.weight"),
            [channels_out, channels_in, kernel],
            device,
        )?;
        let bias = self.param(&format!("{prefix}.bias"), [channels_out], device)?;
        let mut conv = Conv1dConfig::new(channels_in, channels_out, kernel)
            .with_stride(stride)
            .with_padding(PaddingConfig1d::Explicit(padding, padding))
            .init(device);
        conv.weight = weight;
        conv.bias = Some(bias);
        Ok(conv)
    }

    /// `nn.LayerNorm(d)` at `prefix` (PyTorch `weight`/`bias` → burn `gamma`/`beta`).
    pub fn layer_norm(
        &mut self,
        prefix: &str,
        d: usize,
        device: &Device,
    ) -> Result<LayerNorm, EvaluatorError> {
        let gamma = self.param(&format!("{prefix}.weight"), [d], device)?;
        let beta = self.param(&format!("{prefix}.bias"), [d], device)?;
        let mut norm = LayerNormConfig::new(d).init(device);
        norm.gamma = gamma;
        norm.beta = Some(beta);
        Ok(norm)
    }

    /// Errors if tensors are left over: the file holds a layout this code does not know.
    pub fn finish(self) -> Result<(), EvaluatorError> {
        if self.tensors.is_empty() {
            Ok(())
        } else {
            Err(EvaluatorError::UnexpectedTensors {
                source_name: self.source,
                names: self.tensors.into_keys().collect(),
            })
        }
    }
}

/// A float tensor of a PyTorch file as f32 (the evaluator is float32; float64 is narrowed).
fn read_f32(tensor: &PtTensor, source: &str) -> Result<NamedTensor, EvaluatorError> {
    let bytes = tensor
        .read()
        .map_err(|e| EvaluatorError::malformed(source, format!("cannot read tensor data: {e}")))?;
    let data: Vec<f32> = match tensor.dtype() {
        DType::F32 => bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        DType::F64 => bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32)
            .collect(),
        other => {
            return Err(EvaluatorError::malformed(
                source,
                format!("dtype {other:?}; float32 expected"),
            ))
        }
    };
    let shape = tensor.shape().to_vec();
    if data.len() != shape.iter().product::<usize>() {
        return Err(EvaluatorError::malformed(
            source,
            format!(
                "{} values for shape {shape:?} (truncated file?)",
                data.len()
            ),
        ));
    }
    Ok(NamedTensor { shape, data })
}
