//! CLIP's text transformer (Radford et al. 2021, §2.4; the ViT-B/32 text tower the paper
//! conditions on): token + position embeddings → pre-norm causal transformer → `ln_final` →
//! the end-of-text token's state projected by `text_projection`.
//!
//! Two checkpoint layouts load one-to-one:
//! - Hugging Face `CLIPTextModel` / `CLIPTextModelWithProjection` / `CLIPModel`:
//!   `text_model.embeddings.token_embedding.weight`, `text_model.encoder.layers.{i}.self_attn.q_proj`,
//!   `text_model.final_layer_norm`, `text_projection.weight` (a bias-free Linear).
//! - OpenAI `ViT-B-32.pt` state dict: `token_embedding.weight`, `positional_embedding`,
//!   `transformer.resblocks.{i}.attn.in_proj_weight` (q, k, v packed, split here), `ln_final`,
//!   `text_projection` (a raw `(D, P)` matrix applied as `x @ P`).

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::tensor::activation::{gelu, sigmoid};
use burn::tensor::{Device, Int, Tensor};

use super::attention::{causal_bias, SelfAttention, SelfAttentionConfig};
use super::pooling::take_positions;
use super::weights::{linear_from_torch, Loader, WeightFile};
use super::TextError;

/// OpenAI's width per attention head (`heads = width // 64` in `clip/model.py`).
const OPENAI_HEAD_DIM: usize = 64;

/// CLIP's quick-GELU constant: `x · σ(1.702 x)`.
const QUICK_GELU_SCALE: f64 = 1.702;

/// Hyper-parameters of a CLIP text tower; field names follow Hugging Face's `CLIPTextConfig`.
#[derive(Config, Debug)]
pub struct ClipTextConfig {
    /// Vocabulary rows.
    #[config(default = 49408)]
    pub vocab_size: usize,
    /// Width D.
    #[config(default = 512)]
    pub hidden_size: usize,
    /// Feed-forward width.
    #[config(default = 2048)]
    pub intermediate_size: usize,
    /// Transformer layers.
    #[config(default = 12)]
    pub num_hidden_layers: usize,
    /// Attention heads.
    #[config(default = 8)]
    pub num_attention_heads: usize,
    /// Context length K (77).
    #[config(default = 77)]
    pub max_position_embeddings: usize,
    /// Width P of the projected sentence embedding; `None` for `CLIPTextModel` without
    /// projection (the sentence is then the pooled state itself).
    #[config(default = "Some(512)")]
    pub projection_dim: Option<usize>,
    /// `quick_gelu` (every OpenAI CLIP) or `gelu`.
    #[config(default = "String::from(\"quick_gelu\")")]
    pub hidden_act: String,
    /// LayerNorm epsilon.
    #[config(default = 1e-5)]
    pub layer_norm_eps: f64,
}

impl ClipTextConfig {
    /// Every parameter of `CLIPTextModelWithProjection` under its Hugging Face name, with its
    /// shape, in module order: the checkpoint layout [`ClipTextModel`] loads (`text_projection` is
    /// present only with a projection).
    pub fn hf_parameter_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let (d, ff) = (self.hidden_size, self.intermediate_size);
        let mut shapes = vec![
            (
                "text_model.embeddings.token_embedding.weight".to_string(),
                vec![self.vocab_size, d],
            ),
            (
                "text_model.embeddings.position_embedding.weight".to_string(),
                vec![self.max_position_embeddings, d],
            ),
        ];
        for i in 0..self.num_hidden_layers {
            let p = format!("text_model.encoder.layers.{i}");
            for proj in ["q_proj", "k_proj", "v_proj", "out_proj"] {
                shapes.push((format!("{p}.self_attn.{proj}.weight"), vec![d, d]));
                shapes.push((format!("{p}.self_attn.{proj}.bias"), vec![d]));
            }
            for norm in ["layer_norm1", "layer_norm2"] {
                shapes.push((format!("{p}.{norm}.weight"), vec![d]));
                shapes.push((format!("{p}.{norm}.bias"), vec![d]));
            }
            shapes.push((format!("{p}.mlp.fc1.weight"), vec![ff, d]));
            shapes.push((format!("{p}.mlp.fc1.bias"), vec![ff]));
            shapes.push((format!("{p}.mlp.fc2.weight"), vec![d, ff]));
            shapes.push((format!("{p}.mlp.fc2.bias"), vec![d]));
        }
        shapes.push(("text_model.final_layer_norm.weight".to_string(), vec![d]));
        shapes.push(("text_model.final_layer_norm.bias".to_string(), vec![d]));
        if let Some(projection) = self.projection_dim {
            shapes.push(("text_projection.weight".to_string(), vec![projection, d]));
        }
        shapes
    }

    /// ViT-B/32's text tower: 12 layers, 512 wide, 8 heads, 77 tokens, 512-d projection.
    pub fn vit_b_32() -> Self {
        Self::new()
    }

    /// Checks that the sizes fit together.
    pub fn validate(&self) -> Result<(), TextError> {
        let heads = self.num_attention_heads;
        if self.hidden_size == 0 || heads == 0 || !self.hidden_size.is_multiple_of(heads) {
            return Err(TextError::InvalidConfig(format!(
                "CLIP hidden_size {} is not a positive multiple of num_attention_heads {heads}",
                self.hidden_size
            )));
        }
        if self.max_position_embeddings < 2 {
            return Err(TextError::InvalidConfig(
                "CLIP context length must be at least 2".into(),
            ));
        }
        if !matches!(self.hidden_act.as_str(), "quick_gelu" | "gelu") {
            return Err(TextError::InvalidConfig(format!(
                "unsupported CLIP hidden_act `{}`",
                self.hidden_act
            )));
        }
        Ok(())
    }

    /// Random initialisation.
    pub fn init(&self, device: &Device) -> ClipTextModel {
        let d = self.hidden_size;
        let norm = || {
            LayerNormConfig::new(d)
                .with_epsilon(self.layer_norm_eps)
                .init(device)
        };
        let layers = (0..self.num_hidden_layers)
            .map(|_| ClipLayer {
                layer_norm1: norm(),
                self_attn: SelfAttentionConfig::new(d, self.num_attention_heads).init(device),
                layer_norm2: norm(),
                fc1: LinearConfig::new(d, self.intermediate_size).init(device),
                fc2: LinearConfig::new(self.intermediate_size, d).init(device),
                quick_gelu: self.hidden_act == "quick_gelu",
            })
            .collect();
        let positions = Tensor::<2>::zeros([self.max_position_embeddings, d], device);
        ClipTextModel {
            token_embedding: EmbeddingConfig::new(self.vocab_size, d).init(device),
            position_embedding: Param::from_tensor(positions),
            layers,
            final_layer_norm: norm(),
            text_projection: self
                .projection_dim
                .map(|p| LinearConfig::new(d, p).with_bias(false).init(device)),
        }
    }
}

/// The checkpoint layout a CLIP weight file uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClipWeightLayout {
    /// Hugging Face `CLIPTextModel(WithProjection)` / `CLIPModel` names.
    HuggingFace,
    /// OpenAI `clip/model.py` names (`ViT-B-32.pt`).
    OpenAi,
}

impl ClipWeightLayout {
    /// Recognises the layout from the token-embedding name.
    pub fn detect(file: &WeightFile) -> Result<Self, TextError> {
        if file.contains("text_model.embeddings.token_embedding.weight") {
            Ok(Self::HuggingFace)
        } else if file.contains("token_embedding.weight") {
            Ok(Self::OpenAi)
        } else {
            Err(TextError::bad_weights(
                file.path(),
                "unknown checkpoint layout: expected Hugging Face CLIP names \
                 (text_model.embeddings.token_embedding.weight) or OpenAI names (token_embedding.weight)",
            ))
        }
    }
}

/// One pre-norm residual block: `x + attn(ln1(x))`, then `x + mlp(ln2(x))`.
#[derive(Module, Debug)]
pub struct ClipLayer {
    /// `layer_norm1` (OpenAI `ln_1`).
    pub layer_norm1: LayerNorm,
    /// `self_attn.{q,k,v,out}_proj` (OpenAI `attn.in_proj_*`, `attn.out_proj`).
    pub self_attn: SelfAttention,
    /// `layer_norm2` (OpenAI `ln_2`).
    pub layer_norm2: LayerNorm,
    /// `mlp.fc1` (OpenAI `mlp.c_fc`).
    pub fc1: Linear,
    /// `mlp.fc2` (OpenAI `mlp.c_proj`).
    pub fc2: Linear,
    /// Activation: quick-GELU when `true`, exact GELU otherwise.
    pub quick_gelu: bool,
}

impl ClipLayer {
    /// # Shapes
    /// - `x`: `(B, K, D)`, `bias`: `(1, 1, K, K)` causal bias → `(B, K, D)`
    pub fn forward(&self, x: Tensor<3>, bias: Tensor<4>) -> Tensor<3> {
        let x = x.clone() + self.self_attn.forward(self.layer_norm1.forward(x), bias);
        let hidden = self.fc1.forward(self.layer_norm2.forward(x.clone()));
        let hidden = if self.quick_gelu {
            hidden.clone() * sigmoid(hidden.mul_scalar(QUICK_GELU_SCALE))
        } else {
            gelu(hidden)
        };
        x + self.fc2.forward(hidden)
    }
}

/// CLIP's text tower.
#[derive(Module, Debug)]
pub struct ClipTextModel {
    /// `embeddings.token_embedding`.
    pub token_embedding: Embedding,
    /// `embeddings.position_embedding.weight`, `(K, D)`.
    pub position_embedding: Param<Tensor<2>>,
    /// `encoder.layers.{i}`.
    pub layers: Vec<ClipLayer>,
    /// `final_layer_norm` (OpenAI `ln_final`).
    pub final_layer_norm: LayerNorm,
    /// `text_projection`, `(D → P)` without bias; absent in `CLIPTextModel`.
    pub text_projection: Option<Linear>,
}

impl ClipTextModel {
    /// Runs the tower.
    ///
    /// Returns `(sentence, words)`: `ln_final(x)` at each row's end-of-text position, projected,
    /// and `ln_final(x)` at every position, unprojected (SemanticBoost's 77 word rows).
    ///
    /// # Shapes
    /// - `ids`: `(B, K)`, K ≤ the position table
    /// - `end_positions`: B indices of `<|endoftext|>` (valid tokens − 1)
    /// - output: `(B, P)` and `(B, K, D)`
    pub fn forward(&self, ids: Tensor<2, Int>, end_positions: &[usize]) -> (Tensor<2>, Tensor<3>) {
        let [_, len] = ids.dims();
        let device = ids.device();
        let width = self.final_layer_norm.gamma.dims()[0];
        let positions = self
            .position_embedding
            .val()
            .slice([0..len, 0..width])
            .unsqueeze_dim::<3>(0);
        let x = self.token_embedding.forward(ids) + positions;
        let bias = causal_bias(len, &device);
        let x = self
            .layers
            .iter()
            .fold(x, |x, layer| layer.forward(x, bias.clone()));
        let words = self.final_layer_norm.forward(x);
        let pooled = take_positions(words.clone(), end_positions);
        let sentence = match &self.text_projection {
            Some(projection) => projection.forward(pooled),
            None => pooled,
        };
        (sentence, words)
    }

    /// Loads either checkpoint layout; the configuration must match every tensor's shape.
    pub fn load(
        config: &ClipTextConfig,
        file: &WeightFile,
        device: &Device,
    ) -> Result<Self, TextError> {
        config.validate()?;
        let load = Loader { file, device };
        match ClipWeightLayout::detect(file)? {
            ClipWeightLayout::HuggingFace => load_hugging_face(config, &load),
            ClipWeightLayout::OpenAi => load_openai(config, &load),
        }
    }
}

fn load_hugging_face(config: &ClipTextConfig, load: &Loader) -> Result<ClipTextModel, TextError> {
    let (d, ff, eps) = (
        config.hidden_size,
        config.intermediate_size,
        config.layer_norm_eps,
    );
    let layers = (0..config.num_hidden_layers)
        .map(|i| {
            let p = format!("text_model.encoder.layers.{i}");
            Ok(ClipLayer {
                layer_norm1: load.layer_norm(&format!("{p}.layer_norm1"), d, eps)?,
                self_attn: SelfAttention {
                    query: load.linear(&format!("{p}.self_attn.q_proj"), d, d, true)?,
                    key: load.linear(&format!("{p}.self_attn.k_proj"), d, d, true)?,
                    value: load.linear(&format!("{p}.self_attn.v_proj"), d, d, true)?,
                    output: load.linear(&format!("{p}.self_attn.out_proj"), d, d, true)?,
                    n_heads: config.num_attention_heads,
                },
                layer_norm2: load.layer_norm(&format!("{p}.layer_norm2"), d, eps)?,
                fc1: load.linear(&format!("{p}.mlp.fc1"), d, ff, true)?,
                fc2: load.linear(&format!("{p}.mlp.fc2"), ff, d, true)?,
                quick_gelu: config.hidden_act == "quick_gelu",
            })
        })
        .collect::<Result<Vec<_>, TextError>>()?;
    let text_projection = match config.projection_dim {
        Some(p) => Some(load.linear("text_projection", d, p, false)?),
        None => None,
    };
    Ok(ClipTextModel {
        token_embedding: load.embedding(
            "text_model.embeddings.token_embedding.weight",
            config.vocab_size,
            d,
        )?,
        position_embedding: Param::from_tensor(load.tensor(
            "text_model.embeddings.position_embedding.weight",
            [config.max_position_embeddings, d],
        )?),
        layers,
        final_layer_norm: load.layer_norm("text_model.final_layer_norm", d, eps)?,
        text_projection,
    })
}

fn load_openai(config: &ClipTextConfig, load: &Loader) -> Result<ClipTextModel, TextError> {
    let (d, ff, eps) = (
        config.hidden_size,
        config.intermediate_size,
        config.layer_norm_eps,
    );
    let layers = (0..config.num_hidden_layers)
        .map(|i| {
            let p = format!("transformer.resblocks.{i}");
            Ok(ClipLayer {
                layer_norm1: load.layer_norm(&format!("{p}.ln_1"), d, eps)?,
                self_attn: load_packed_attention(
                    load,
                    &format!("{p}.attn"),
                    d,
                    config.num_attention_heads,
                )?,
                layer_norm2: load.layer_norm(&format!("{p}.ln_2"), d, eps)?,
                fc1: load.linear(&format!("{p}.mlp.c_fc"), d, ff, true)?,
                fc2: load.linear(&format!("{p}.mlp.c_proj"), ff, d, true)?,
                quick_gelu: config.hidden_act == "quick_gelu",
            })
        })
        .collect::<Result<Vec<_>, TextError>>()?;
    let text_projection = match config.projection_dim {
        // Stored as (D, P) and applied as x @ P: already burn's (in, out) layout.
        Some(p) => Some(Linear {
            weight: Param::from_tensor(load.tensor("text_projection", [d, p])?),
            bias: None,
        }),
        None => None,
    };
    Ok(ClipTextModel {
        token_embedding: load.embedding("token_embedding.weight", config.vocab_size, d)?,
        position_embedding: Param::from_tensor(
            load.tensor("positional_embedding", [config.max_position_embeddings, d])?,
        ),
        layers,
        final_layer_norm: load.layer_norm("ln_final", d, eps)?,
        text_projection,
    })
}

/// Splits `nn.MultiheadAttention`'s packed `in_proj_weight (3D, D)` / `in_proj_bias (3D)` into
/// query, key and value (in that order, as PyTorch packs them).
fn load_packed_attention(
    load: &Loader,
    prefix: &str,
    d: usize,
    n_heads: usize,
) -> Result<SelfAttention, TextError> {
    let weight = load.tensor(&format!("{prefix}.in_proj_weight"), [3 * d, d])?;
    let bias = load.tensor(&format!("{prefix}.in_proj_bias"), [3 * d])?;
    let part = |i: usize| {
        linear_from_torch(
            weight.clone().slice([i * d..(i + 1) * d, 0..d]),
            Some(bias.clone().slice(i * d..(i + 1) * d)),
        )
    };
    Ok(SelfAttention {
        query: part(0),
        key: part(1),
        value: part(2),
        output: load.linear(&format!("{prefix}.out_proj"), d, d, true)?,
        n_heads,
    })
}

/// Reads an OpenAI state dict's sizes from its tensors (the `.pt` carries no config), as
/// `clip/model.py::build_model` does.
pub(crate) fn openai_config_from_shapes(file: &WeightFile) -> Result<ClipTextConfig, TextError> {
    let shape = |name: &str| {
        file.shape(name)
            .map(<[usize]>::to_vec)
            .ok_or_else(|| TextError::MissingTensor {
                path: file.path().to_path_buf(),
                name: name.to_string(),
            })
    };
    let token = shape("token_embedding.weight")?;
    let positions = shape("positional_embedding")?;
    let fc = shape("transformer.resblocks.0.mlp.c_fc.weight")?;
    let projection = file.shape("text_projection").map(|s| s[s.len() - 1]);
    let layers = (0..)
        .take_while(|i| file.contains(&format!("transformer.resblocks.{i}.ln_1.weight")))
        .count();
    let (vocab, width) = (token[0], token[token.len() - 1]);
    Ok(ClipTextConfig::new()
        .with_vocab_size(vocab)
        .with_hidden_size(width)
        .with_intermediate_size(fc[0])
        .with_num_hidden_layers(layers)
        .with_num_attention_heads((width / OPENAI_HEAD_DIM).max(1))
        .with_max_position_embeddings(positions[0])
        .with_projection_dim(projection))
}
