//! CAMD, the Context-Attuned Motion Denoiser of SemanticBoost (paper §3.2): DEFE frame tokens,
//! a condition token from the sentence and time, and the SAD decoder cross-attending to the word
//! tokens. One config covers the released `camd` / `ncamd` variants and the `defe_only` /
//! `sad_only` ablations (reference: `testdata/reference/denoisers/README.md`).
//!
//! Forward (camd): pad x to `num_frames` with zeros (padding is part of the model: nothing is
//! masked); `g` = conv-encoder token; frames = `DEFE(x)`; `c = embed_text([s; words])`, zeroed
//! **after** the Linear when the condition is dropped; `k = fuse(c, e_t)`;
//! `z = [k_0; frames] (+ pe)`; SAD with memory `k_1..`; `poseFinal(z_1..)` cut back to N.

mod condition;
mod conv_encoder;
mod defe;
mod sad;

pub use condition::{ConditionCompressor, ConditionCompressorConfig, TimeTextFusion};
pub use conv_encoder::{
    down_conv_index, res_block_index, ConvEncoder, ConvEncoderConfig, DownBlock, ResConvBlock,
};
pub use defe::{Defe, DefeConfig};
pub use sad::{Sad, SadConfig};

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Bool, Device, Int, Tensor};
use serde::{Deserialize, Serialize};

use crate::denoiser::{Denoiser, TextCondition};
use crate::layers::ForwardRows;
use crate::layers::{
    Activation, FeedForwardKind, NormKind, RefinedLayerConfig, TimestepEmbedder,
    TimestepEmbedderConfig,
};
use crate::mdm::sinusoid_tensor;

/// How frame tokens are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameEncoder {
    /// `poseEmbedding` + DEFE (global token, 2D fusion, compression).
    Defe,
    /// `poseEmbedding` only (the `sad_only` ablation).
    Linear,
}

/// Positional information of the decoder sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionalEncoding {
    /// Sinusoid `pe[0:1+N]` added to `[k_0; frames]` (camd); words get none.
    Additive,
    /// RoPE on q/k of both decoder attentions with stored `freqs_cis` (ncamd).
    Rope,
}

/// Configuration of [`Camd`]. Presets: [`CamdConfig::camd`], [`CamdConfig::ncamd`],
/// [`CamdConfig::defe_only`], [`CamdConfig::sad_only`].
#[derive(Config, Debug)]
pub struct CamdConfig {
    /// Motion feature width F (269 = 263 + 6 for the SemanticBoost representation).
    #[config(default = 269)]
    pub input_feats: usize,
    /// Latent width D.
    #[config(default = 512)]
    pub latent_dim: usize,
    /// Decoder layers.
    #[config(default = 8)]
    pub num_layers: usize,
    /// Heads (decoder and the 2D-wide layers).
    #[config(default = 4)]
    pub num_heads: usize,
    /// Nominal feed-forward size (SwiGLU hidden is derived from it).
    #[config(default = 1024)]
    pub ff_size: usize,
    /// Width of the sentence and word embeddings (CLIP: 512).
    #[config(default = 512)]
    pub text_dim: usize,
    /// Frames the model always runs on (shorter clips are zero-padded).
    #[config(default = 196)]
    pub num_frames: usize,
    /// DEFE or plain frame embedding.
    #[config(default = "FrameEncoder::Defe")]
    pub frame_encoder: FrameEncoder,
    /// Whether the decoder cross-attends to the words (SAD) or only self-attends.
    #[config(default = true)]
    pub cross_attention: bool,
    /// Additive sinusoid or RoPE.
    #[config(default = "PositionalEncoding::Additive")]
    pub positional: PositionalEncoding,
    /// Time/text fusion.
    #[config(default = "TimeTextFusion::Add")]
    pub fusion: TimeTextFusion,
    /// Norm of the transformer layers.
    #[config(default = "NormKind::Rms")]
    pub norm: NormKind,
    /// Epsilon of the transformer norms (1e-5 everywhere in the reference).
    #[config(default = 1e-5)]
    pub norm_eps: f64,
    /// Feed-forward of the transformer layers.
    #[config(default = "FeedForwardKind::Swiglu")]
    pub feed_forward: FeedForwardKind,
    /// Conv biases in the conv encoder.
    #[config(default = false)]
    pub conv_bias: bool,
    /// Norm of the conv encoder's residual blocks.
    #[config(default = "NormKind::Rms")]
    pub conv_norm: NormKind,
    /// Epsilon of the conv-block norms (camd 1e-6, ncamd 1e-5).
    #[config(default = 1e-6)]
    pub conv_norm_eps: f64,
    /// Activation of the conv encoder.
    #[config(default = "Activation::Silu")]
    pub conv_activation: Activation,
    /// Downsampling stages of the conv encoder.
    #[config(default = 6)]
    pub conv_down_blocks: usize,
    /// Whether cross-attention honours `TextCondition::word_mask` (the reference does not).
    #[config(default = false)]
    pub mask_words: bool,
}

impl CamdConfig {
    /// SemanticBoost `camd` (`llama_decoder_static`, txt_tokens 1, RMSNorm, SiLU, no conv bias).
    pub fn camd() -> Self {
        Self::new()
    }

    /// SemanticBoost `ncamd` (`llama_decoder_rope`, txt_tokens 2, LayerNorm, ReLU, conv bias).
    pub fn ncamd() -> Self {
        Self::new()
            .with_positional(PositionalEncoding::Rope)
            .with_fusion(TimeTextFusion::Layer)
            .with_conv_bias(true)
            .with_conv_norm(NormKind::Layer)
            .with_conv_norm_eps(1e-5)
            .with_conv_activation(Activation::Relu)
    }

    /// Ablation: DEFE frame tokens, decoder without cross-attention (sentence token only).
    pub fn defe_only() -> Self {
        Self::new().with_cross_attention(false)
    }

    /// Ablation: plain frame embedding, SAD decoder with cross-attention.
    pub fn sad_only() -> Self {
        Self::new().with_frame_encoder(FrameEncoder::Linear)
    }

    /// Checks the sizes.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::ModelError::InvalidConfig(m));
        if self.latent_dim == 0
            || self.num_heads == 0
            || !self.latent_dim.is_multiple_of(self.num_heads)
        {
            return bad(format!(
                "camd: latent_dim {} must be a positive multiple of num_heads {}",
                self.latent_dim, self.num_heads
            ));
        }
        if self.positional == PositionalEncoding::Rope
            && !(self.latent_dim / self.num_heads).is_multiple_of(2)
        {
            return bad("camd: RoPE needs an even head width".into());
        }
        if !self.latent_dim.is_multiple_of(2) {
            return bad("camd: latent_dim must be even (sinusoid pairs)".into());
        }
        if self.num_frames == 0 || self.input_feats == 0 || self.ff_size == 0 || self.text_dim == 0
        {
            return bad(
                "camd: num_frames, input_feats, ff_size and text_dim must be positive".into(),
            );
        }
        Ok(())
    }

    /// Rows of the RoPE tables (`2 · num_frames` as in the reference).
    pub fn rope_rows(&self) -> usize {
        2 * self.num_frames
    }

    fn layer(&self, d_model: usize, cross: bool, rope: bool) -> RefinedLayerConfig {
        RefinedLayerConfig::new(
            d_model,
            self.num_heads,
            self.ff_size,
            self.feed_forward,
            self.norm,
            self.norm_eps,
            cross,
        )
        .with_rope_rows(rope.then(|| self.rope_rows()))
    }

    /// Config of the DEFE part.
    pub fn defe(&self) -> DefeConfig {
        DefeConfig::new(
            ConvEncoderConfig::new(
                self.input_feats,
                self.latent_dim,
                self.conv_bias,
                self.conv_norm,
                self.conv_norm_eps,
                self.conv_activation,
            )
            .with_down_blocks(self.conv_down_blocks),
            self.layer(2 * self.latent_dim, false, false),
        )
    }

    /// Config of the SAD decoder.
    pub fn sad(&self) -> SadConfig {
        let rope = self.positional == PositionalEncoding::Rope;
        SadConfig::new(
            self.layer(self.latent_dim, self.cross_attention, rope),
            self.num_layers,
        )
    }

    /// Builds the module (random init; load weights with [`crate::import`]).
    pub fn init(&self, device: &Device) -> Camd {
        let d = self.latent_dim;
        Camd {
            pose_embedding: LinearConfig::new(self.input_feats, d).init(device),
            defe: (self.frame_encoder == FrameEncoder::Defe).then(|| self.defe().init(device)),
            embed_timestep: TimestepEmbedderConfig::new(d).init(device),
            embed_text: LinearConfig::new(self.text_dim, d).init(device),
            condition_compress: (self.fusion == TimeTextFusion::Layer).then(|| {
                ConditionCompressorConfig::new(self.layer(2 * d, false, false), d).init(device)
            }),
            decoder: self.sad().init(device),
            pose_final: LinearConfig::new(d, self.input_feats).init(device),
            pe: sinusoid_tensor(d, device),
            additive_pe: self.positional == PositionalEncoding::Additive,
            cross_attention: self.cross_attention,
            mask_words: self.mask_words,
            num_frames: self.num_frames,
            input_feats: self.input_feats,
        }
    }
}

/// CAMD and its ablations. Checkpoint names: `input_process.poseEmbedding`, DEFE
/// (`code_full`, `encode_compress`), `embed_timestep`, `embed_text`, `condition_compress`,
/// `seqTransEncoder.layers`, `output_process.poseFinal`.
#[derive(Module, Debug)]
pub struct Camd {
    /// `input_process.poseEmbedding`.
    pub pose_embedding: Linear,
    /// DEFE (absent in `sad_only`).
    pub defe: Option<Defe>,
    /// `embed_timestep`.
    pub embed_timestep: TimestepEmbedder,
    /// `embed_text`.
    pub embed_text: Linear,
    /// `condition_compress` (fusion `layer` only).
    pub condition_compress: Option<ConditionCompressor>,
    /// SAD decoder (`seqTransEncoder`).
    pub decoder: Sad,
    /// `output_process.poseFinal`.
    pub pose_final: Linear,
    /// Sinusoid table `(5000, D)`: built, never stored.
    pub pe: Tensor<2>,
    /// Whether `pe` is added to the decoder input.
    pub additive_pe: bool,
    /// Whether the decoder cross-attends to the words.
    pub cross_attention: bool,
    /// Whether the word mask is honoured.
    pub mask_words: bool,
    /// Internal frame count (padding target).
    pub num_frames: usize,
    /// Feature width F.
    pub input_feats: usize,
}

impl Camd {
    /// Zero-pads `(B, N, F)` to `(B, num_frames, F)`.
    fn pad_frames(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, n, f] = x.dims();
        if n >= self.num_frames {
            return x;
        }
        let zeros = Tensor::zeros([b, self.num_frames - n, f], &x.device());
        Tensor::cat(vec![x, zeros], 1)
    }

    /// Text rows fed to `embed_text`: `[sentence; words]`, or the sentence alone without
    /// cross-attention.
    fn text_rows(&self, text: &TextCondition) -> Tensor<3> {
        let sentence = text.sentence.clone().unsqueeze_dim::<3>(1);
        if self.cross_attention {
            Tensor::cat(vec![sentence, text.words.clone()], 1)
        } else {
            sentence
        }
    }

    /// Condition rows `k` `(B, R, D)`.
    fn condition(&self, text: &TextCondition, drop: Tensor<1, Bool>, e_t: Tensor<2>) -> Tensor<3> {
        // SemanticBoost drops the condition AFTER embed_text (bias included).
        let keep = drop.bool_not().float().reshape([-1, 1, 1]);
        let c = self.embed_text.forward(self.text_rows(text)) * keep;
        match &self.condition_compress {
            Some(fusion) => fusion.forward(c, e_t),
            None => c + e_t.unsqueeze_dim::<3>(1),
        }
    }
}

impl Camd {
    /// The frame tokens, the text- and time-independent half of a forward: `poseEmbedding`
    /// then DEFE (or `poseEmbedding` alone in `sad_only`). Clips that share `x_t` (both halves
    /// of a guidance pair) share these.
    ///
    /// # Shapes
    /// - `x_t`: `(B, N, F)`, N ≤ `num_frames`
    /// - output: `(B, num_frames, D)`
    pub fn frame_tokens(&self, x_t: Tensor<3>) -> Tensor<3> {
        let x = self.pad_frames(x_t);
        let frames = self.pose_embedding.forward_rows(x.clone());
        match &self.defe {
            Some(defe) => defe.forward(x, frames),
            None => frames,
        }
    }

    /// The rest of the forward from [`Self::frame_tokens`]: condition, SAD, `poseFinal`.
    ///
    /// # Shapes
    /// - `frames`: `(B, num_frames, D)`, `timesteps`: `(B)`, `drop_condition`: `(B)`
    /// - `text`: sentence `(B, text_dim)`, words `(B, K, text_dim)`, word_mask `(B, K)`
    /// - output: `(B, frames_out, F)`
    pub fn denoise_frames(
        &self,
        frames: Tensor<3>,
        frames_out: usize,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
    ) -> Tensor<3> {
        let e_t = self.embed_timestep.forward(timesteps, &self.pe);
        let k = self.condition(text, drop_condition, e_t);
        let rows = k.dims()[1];
        let mut z = Tensor::cat(vec![k.clone().narrow(1, 0, 1), frames], 1);
        if self.additive_pe {
            let len = z.dims()[1];
            z = z + self.pe.clone().narrow(0, 0, len).unsqueeze_dim::<3>(0);
        }
        let words = (self.cross_attention && rows > 1).then(|| k.narrow(1, 1, rows - 1));
        let word_mask =
            (self.mask_words && words.is_some()).then(|| text.word_mask.clone().bool_not());
        let z = self.decoder.forward(z, words.as_ref(), word_mask);
        self.pose_final.forward_rows(z.narrow(1, 1, frames_out))
    }
}

impl Denoiser for Camd {
    /// # Shapes
    /// - `x_t`: `(B, N, F)`, N ≤ `num_frames`
    /// - `text`: sentence `(B, text_dim)`, words `(B, K, text_dim)`, word_mask `(B, K)`
    /// - `drop_condition`: `(B)`
    /// - `frame_mask`: ignored (the reference attends to padded frames)
    /// - output: `(B, N, F)`
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        _frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let n = x_t.dims()[1];
        let frames = self.frame_tokens(x_t);
        self.denoise_frames(frames, n, timesteps, text, drop_condition)
    }

    fn feature_dim(&self) -> usize {
        self.input_feats
    }

    fn max_frames(&self) -> usize {
        self.num_frames
    }
}
