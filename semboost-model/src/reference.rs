//! Reader and runner for the reference fixture folders of
//! `testdata/reference/denoisers/<name>/` (`config.json`, `weights.safetensors`,
//! `inputs.safetensors`, `outputs.safetensors`), shared by the golden tests and
//! `semboost forward`. Sizes are read from `config.json`, never assumed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::tensor::{Bool, Device, Int, Tensor, TensorData};
use safetensors::{Dtype, SafeTensors};
use serde_json::Value;

use crate::any_denoiser::AnyDenoiser;
use crate::camd::CamdConfig;
use crate::config::DenoiserConfig;
use crate::denoiser::{denoise_guided, TextCondition};
use crate::error::{ModelError, Result};
use crate::mdm::MdmConfig;

/// One input tensor of a fixture.
#[derive(Debug, Clone)]
pub enum InputTensor {
    /// Float values.
    Float(Vec<usize>, Vec<f32>),
    /// Integer values (timesteps, lengths, flags, masks).
    Int(Vec<usize>, Vec<i64>),
}

/// A fixture folder.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// The folder.
    pub dir: PathBuf,
    /// `arch` of `config.json` (`camd`, `ncamd` or `mdm`).
    pub arch: String,
    /// Model config built from `config.json`.
    pub config: DenoiserConfig,
    /// Case suffixes (`""`, `"_short"`, `"_maskframes"`, ...).
    pub cases: Vec<String>,
    /// Output names in `outputs.safetensors` order of the config.
    pub output_names: Vec<String>,
    inputs: BTreeMap<String, InputTensor>,
}

fn format_err(path: &Path, message: impl Into<String>) -> ModelError {
    ModelError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn usize_at(v: &Value, path: &Path, keys: &[&str]) -> Result<usize> {
    let mut cur = v;
    for k in keys {
        cur = &cur[*k];
    }
    cur.as_u64()
        .map(|x| x as usize)
        .ok_or_else(|| format_err(path, format!("missing integer {}", keys.join("."))))
}

fn f64_at(v: &Value, path: &Path, keys: &[&str]) -> Result<f64> {
    let mut cur = v;
    for k in keys {
        cur = &cur[*k];
    }
    cur.as_f64()
        .ok_or_else(|| format_err(path, format!("missing number {}", keys.join("."))))
}

/// Builds our config from a fixture's `config.json`.
pub fn config_from_json(v: &Value, path: &Path) -> Result<(String, DenoiserConfig)> {
    let arch = v["arch"]
        .as_str()
        .ok_or_else(|| format_err(path, "missing `arch`"))?
        .to_string();
    let m = &v["model"];
    let get = |k: &str| usize_at(m, path, &[k]);
    let config = match arch.as_str() {
        "mdm" => DenoiserConfig::Mdm(
            MdmConfig::new()
                .with_input_feats(get("input_feats")?)
                .with_latent_dim(get("latent_dim")?)
                .with_num_layers(get("num_layers")?)
                .with_num_heads(get("num_heads")?)
                .with_ff_size(get("ff_size")?)
                .with_text_dim(usize_at(m, path, &["text", "clip_dim"])?),
        ),
        "camd" | "ncamd" => {
            let base = if arch == "camd" {
                CamdConfig::camd()
            } else {
                CamdConfig::ncamd()
            };
            let conv = &m["conv_encoder"];
            let conv_blocks = conv["layers"]
                .as_array()
                .map(|l| l.iter().filter(|x| x["op"] == "ResConv1DBlock").count())
                .ok_or_else(|| format_err(path, "missing model.conv_encoder.layers"))?;
            DenoiserConfig::Camd(
                base.with_input_feats(get("input_feats")?)
                    .with_latent_dim(get("latent_dim")?)
                    .with_num_layers(get("num_layers")?)
                    .with_num_heads(get("num_heads")?)
                    .with_ff_size(get("ff_size")?)
                    .with_num_frames(get("num_frames")?)
                    .with_text_dim(usize_at(m, path, &["text", "clip_dim"])?)
                    .with_norm_eps(f64_at(m, path, &["decoder_layer", "norm_eps"])?)
                    .with_conv_norm_eps(f64_at(conv, path, &["norm_eps"])?)
                    .with_conv_bias(conv["bias"].as_bool().unwrap_or(arch == "ncamd"))
                    .with_conv_down_blocks(conv_blocks),
            )
        }
        other => return Err(format_err(path, format!("unknown arch `{other}`"))),
    };
    config.validate()?;
    Ok((arch, config))
}

/// Reads a safetensors file of float and integer tensors.
pub fn read_inputs(path: &Path) -> Result<BTreeMap<String, InputTensor>> {
    let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file = SafeTensors::deserialize(&bytes)
        .map_err(|e| format_err(path, format!("not a safetensors file: {e}")))?;
    let mut out = BTreeMap::new();
    for (name, view) in file.tensors() {
        let shape = view.shape().to_vec();
        let d = view.data();
        let t = match view.dtype() {
            Dtype::F32 => InputTensor::Float(
                shape,
                d.chunks_exact(4)
                    .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                    .collect(),
            ),
            Dtype::I64 => InputTensor::Int(
                shape,
                d.chunks_exact(8)
                    .map(|b| i64::from_le_bytes(b.try_into().unwrap()))
                    .collect(),
            ),
            Dtype::U8 | Dtype::BOOL => {
                InputTensor::Int(shape, d.iter().map(|&b| b as i64).collect())
            }
            other => {
                return Err(format_err(
                    path,
                    format!("`{name}` has unsupported dtype {other:?}"),
                ))
            }
        };
        out.insert(name, t);
    }
    Ok(out)
}

impl Fixture {
    /// Opens a fixture folder.
    pub fn open(dir: &Path) -> Result<Self> {
        let cfg_path = dir.join("config.json");
        let text = semboost_motion::io::read_text(&cfg_path).map_err(|source| ModelError::Io {
            path: cfg_path.clone(),
            source,
        })?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| format_err(&cfg_path, format!("invalid JSON: {e}")))?;
        let (arch, config) = config_from_json(&v, &cfg_path)?;
        let cases = match arch.as_str() {
            "mdm" => v["fixture"]["variants"]
                .as_object()
                .map(|o| o.keys().cloned().collect()),
            _ => v["fixture"]["cases"].as_array().map(|a| {
                a.iter()
                    .filter_map(|c| c["suffix"].as_str().map(String::from))
                    .collect()
            }),
        }
        .ok_or_else(|| format_err(&cfg_path, "missing fixture cases/variants"))?;
        let output_names = v["outputs"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|o| o["name"].as_str().map(String::from))
                    .collect()
            })
            .ok_or_else(|| format_err(&cfg_path, "missing outputs"))?;
        let inputs = read_inputs(&dir.join("inputs.safetensors"))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            arch,
            config,
            cases,
            output_names,
            inputs,
        })
    }

    /// Builds the model and loads `weights.safetensors`.
    pub fn load_model(&self, device: &Device) -> Result<AnyDenoiser> {
        self.load_model_from(&self.dir.join("weights.safetensors"), device)
    }

    /// Builds the model and loads `weights` instead: any checkpoint file
    /// [`DenoiserConfig::load_reference`] reads (safetensors, `.pth`/`.pt`/`.tar` zip pickles,
    /// `ema` / `model_avg` / `model` containers, packed or split attention).
    pub fn load_model_from(&self, weights: &Path, device: &Device) -> Result<AnyDenoiser> {
        self.config.load_reference(weights, device)
    }

    fn input(&self, name: &str) -> Result<&InputTensor> {
        self.inputs.get(name).ok_or_else(|| {
            format_err(
                &self.dir.join("inputs.safetensors"),
                format!("missing input `{name}`"),
            )
        })
    }

    fn float<const D: usize>(&self, name: &str, device: &Device) -> Result<Tensor<D>> {
        match self.input(name)? {
            InputTensor::Float(shape, data)
                if shape.len() == D && shape.iter().product::<usize>() != data.len() =>
            {
                Err(format_err(
                    &self.dir,
                    format!("`{name}` has shape {shape:?} but {} values", data.len()),
                ))
            }
            InputTensor::Float(_, data) if data.iter().any(|v| !v.is_finite()) => Err(format_err(
                &self.dir,
                format!("`{name}` holds a non-finite value (NaN or ±inf)"),
            )),
            InputTensor::Float(shape, data) if shape.len() == D => Ok(Tensor::from_data(
                TensorData::new(data.clone(), shape.clone()),
                device,
            )),
            _ => Err(format_err(
                &self.dir,
                format!("`{name}` is not a rank-{D} float tensor"),
            )),
        }
    }

    fn ints(&self, name: &str) -> Result<(Vec<usize>, Vec<i64>)> {
        match self.input(name)? {
            InputTensor::Int(shape, data) => Ok((shape.clone(), data.clone())),
            _ => Err(format_err(
                &self.dir,
                format!("`{name}` is not an integer tensor"),
            )),
        }
    }

    /// Text condition of the fixture (MDM fixtures have no words: a single zero row stands in).
    pub fn text(&self, device: &Device) -> Result<TextCondition> {
        let sentence: Tensor<2> = self.float("text_sentence", device)?;
        let [b, ds] = sentence.dims();
        let words: Tensor<3> = if self.inputs.contains_key("text_words") {
            self.float("text_words", device)?
        } else {
            Tensor::zeros([b, 1, ds], device)
        };
        let k = words.dims()[1];
        let word_mask =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![true; b * k], [b, k]), device);
        Ok(TextCondition {
            sentence,
            words,
            word_mask,
        })
    }

    /// Runs every case (cond, uncond, guided from one 2B forward) and returns the outputs
    /// under the fixture's output names.
    pub fn run(&self, model: &AnyDenoiser, device: &Device) -> Result<Vec<(String, Tensor<3>)>> {
        let text = self.text(device)?;
        let (_, t) = self.ints("timesteps")?;
        let b = t.len();
        if b == 0 {
            return Err(format_err(&self.dir, "`timesteps` is empty"));
        }
        let timesteps = Tensor::<1, Int>::from_data(TensorData::new(t.clone(), [b]), device);
        let scale: Tensor<1> = self.float("guidance_scale", device)?;
        let mut out = Vec::new();
        for case in &self.cases {
            let (x_t, mask) = match self.arch.as_str() {
                // MDM: one x_t; `_maskframes` is the same weights with mask_frames on.
                "mdm" => (
                    self.float::<3>("x_t", device)?,
                    self.frame_mask(case, device)?,
                ),
                _ => (self.float::<3>(&format!("x_t{case}"), device)?, None),
            };
            model.check_inputs(x_t.dims(), &t, &text, mask.as_ref().map(|m| m.dims()))?;
            let model = match (model, case.as_str()) {
                (AnyDenoiser::Mdm(m), "_maskframes") => {
                    AnyDenoiser::Mdm(m.clone().with_mask_frames(true))
                }
                (m, _) => m.clone(),
            };
            let pred = denoise_guided(&model, x_t, timesteps.clone(), &text, scale.clone(), mask);
            out.push((format!("x0_cond{case}"), pred.cond));
            out.push((format!("x0_uncond{case}"), pred.uncond));
            out.push((format!("x0_guided{case}"), pred.guided));
        }
        Ok(out)
    }

    fn frame_mask(&self, case: &str, device: &Device) -> Result<Option<Tensor<2, Bool>>> {
        if case != "_maskframes" {
            return Ok(None);
        }
        let (shape, data) = self.ints("frame_mask")?;
        if shape.len() != 2 || shape.iter().product::<usize>() != data.len() {
            return Err(format_err(
                &self.dir,
                format!(
                    "`frame_mask` has shape {shape:?} and {} values; expected (B, N)",
                    data.len()
                ),
            ));
        }
        let valid: Vec<bool> = data.iter().map(|&v| v != 0).collect();
        Ok(Some(Tensor::from_data(
            TensorData::new(valid, shape),
            device,
        )))
    }
}

impl Fixture {
    /// Runs `model` on every case and returns each output's largest absolute difference from
    /// `outputs.safetensors` (NaN when an output is NaN where the reference is not).
    pub fn max_abs_errors(
        &self,
        model: &AnyDenoiser,
        device: &Device,
    ) -> Result<Vec<(String, f32)>> {
        let expected = read_outputs(&self.dir)?;
        let path = self.dir.join("outputs.safetensors");
        self.run(model, device)?
            .into_iter()
            .map(|(name, tensor)| {
                let (shape, want) = expected
                    .get(&name)
                    .ok_or_else(|| format_err(&path, format!("no output `{name}`")))?;
                if tensor.dims().as_slice() != shape.as_slice() {
                    return Err(format_err(
                        &path,
                        format!("`{name}` is {shape:?}, ours {:?}", tensor.dims()),
                    ));
                }
                let got = tensor
                    .into_data()
                    .try_to_vec::<f32>()
                    .map_err(|e| format_err(&path, format!("`{name}`: {e:?}")))?;
                let err = got
                    .iter()
                    .zip(want)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, |m, d| if d.is_nan() || d > m { d } else { m });
                Ok((name, err))
            })
            .collect()
    }
}

/// A float tensor read from a file: shape and row-major values.
pub type FloatTensor = (Vec<usize>, Vec<f32>);

/// Reads `outputs.safetensors` of a fixture as float tensors by name.
pub fn read_outputs(dir: &Path) -> Result<BTreeMap<String, FloatTensor>> {
    let path = dir.join("outputs.safetensors");
    read_inputs(&path)?
        .into_iter()
        .map(|(k, v)| match v {
            InputTensor::Float(s, d) => Ok((k, (s, d))),
            InputTensor::Int(..) => Err(format_err(&path, format!("`{k}` is not float"))),
        })
        .collect()
}
