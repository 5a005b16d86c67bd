//! The MDM baseline (Tevet et al. 2023, `model/mdm.py`, `trans_enc`), as the reference fixture
//! `testdata/reference/denoisers/mdm` specifies it:
//!
//! 1. `c = embed_text(drop ? 0 : sentence)` — zeroing happens **before** the Linear, so the
//!    unconditional text token is `embed_text.bias`; condition token `c + e_t`.
//! 2. `z = [cond; poseEmbedding(x)] + pe[0:N+1]`.
//! 3. L post-norm encoder layers, optional key padding mask `[False] + (frame ≥ length)`.
//! 4. `poseFinal(z[1..])`.

mod encoder_layer;

pub use encoder_layer::{
    MdmEncoderLayer, MdmEncoderLayerConfig, PackedSelfAttention, MDM_LAYER_NORM_EPS,
};

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};

use crate::denoiser::{Denoiser, TextCondition};
use crate::layers::sinusoid::{sinusoid_table, SINUSOID_ROWS};
use crate::layers::ForwardRows;
use crate::layers::{TimestepEmbedder, TimestepEmbedderConfig};

/// Configuration of [`Mdm`]. Defaults are the released `humanml_trans_enc_512` model.
#[derive(Config, Debug)]
pub struct MdmConfig {
    /// Motion feature width F (263 for HumanML3D).
    #[config(default = 263)]
    pub input_feats: usize,
    /// Latent width D.
    #[config(default = 512)]
    pub latent_dim: usize,
    /// Encoder layers.
    #[config(default = 8)]
    pub num_layers: usize,
    /// Heads.
    #[config(default = 4)]
    pub num_heads: usize,
    /// Feed-forward width.
    #[config(default = 1024)]
    pub ff_size: usize,
    /// Width of the sentence embedding (CLIP: 512).
    #[config(default = 512)]
    pub text_dim: usize,
    /// Whether the model was trained with `--mask_frames` (then `frame_mask` is honoured).
    #[config(default = false)]
    pub mask_frames: bool,
}

impl MdmConfig {
    /// Checks the sizes.
    pub fn validate(&self) -> crate::Result<()> {
        if self.latent_dim == 0
            || self.num_heads == 0
            || !self.latent_dim.is_multiple_of(self.num_heads)
        {
            return Err(crate::ModelError::InvalidConfig(format!(
                "mdm: latent_dim {} must be a positive multiple of num_heads {}",
                self.latent_dim, self.num_heads
            )));
        }
        if self.input_feats == 0 || self.ff_size == 0 || self.text_dim == 0 {
            return Err(crate::ModelError::InvalidConfig(
                "mdm: input_feats, ff_size and text_dim must be positive".into(),
            ));
        }
        Ok(())
    }

    /// Builds the module (random init; load weights with [`crate::import`]).
    pub fn init(&self, device: &Device) -> Mdm {
        let d = self.latent_dim;
        let layer = MdmEncoderLayerConfig::new(d, self.num_heads, self.ff_size);
        Mdm {
            pose_embedding: LinearConfig::new(self.input_feats, d).init(device),
            embed_timestep: TimestepEmbedderConfig::new(d).init(device),
            embed_text: LinearConfig::new(self.text_dim, d).init(device),
            layers: (0..self.num_layers).map(|_| layer.init(device)).collect(),
            pose_final: LinearConfig::new(d, self.input_feats).init(device),
            pe: sinusoid_tensor(d, device),
            mask_frames: self.mask_frames,
            input_feats: self.input_feats,
        }
    }
}

/// Builds the `(5000, D)` sinusoid table once per model (kept as a non-persistent constant).
pub(crate) fn sinusoid_tensor(d: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(
        TensorData::new(sinusoid_table(SINUSOID_ROWS, d), [SINUSOID_ROWS, d]),
        device,
    )
}

/// MDM. Checkpoint names: `input_process.poseEmbedding`, `embed_timestep.time_embed.{0,2}`,
/// `embed_text`, `seqTransEncoder.layers.{i}.*`, `output_process.poseFinal`.
#[derive(Module, Debug)]
pub struct Mdm {
    /// `input_process.poseEmbedding`.
    pub pose_embedding: Linear,
    /// `embed_timestep`.
    pub embed_timestep: TimestepEmbedder,
    /// `embed_text`.
    pub embed_text: Linear,
    /// `seqTransEncoder.layers`.
    pub layers: Vec<MdmEncoderLayer>,
    /// `output_process.poseFinal`.
    pub pose_final: Linear,
    /// Sinusoid table `(5000, D)`: built, never stored (a constant, not a parameter).
    pub pe: Tensor<2>,
    /// Whether `frame_mask` is honoured (`mask_frames` models).
    pub mask_frames: bool,
    /// Feature width F.
    pub input_feats: usize,
}

impl Mdm {
    /// Switches key padding masking on or off (the same weights serve both modes).
    pub fn with_mask_frames(mut self, mask_frames: bool) -> Self {
        self.mask_frames = mask_frames;
        self
    }

    /// Latent width D.
    pub fn latent_dim(&self) -> usize {
        self.pe.dims()[1]
    }
}

impl Denoiser for Mdm {
    /// # Shapes
    /// - `x_t`: `(B, N, F)`, N < 5000
    /// - `text.sentence`: `(B, text_dim)`; `words`/`word_mask` are not used
    /// - `drop_condition`: `(B)`
    /// - `frame_mask`: optional `(B, N)`, used only when `mask_frames` is on
    /// - output: `(B, N, F)`
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let [b, n, _] = x_t.dims();
        let d = self.latent_dim();
        let e_t = self.embed_timestep.forward(timesteps, &self.pe);
        let keep = drop_condition.bool_not().float().unsqueeze_dim::<2>(1);
        let c = self.embed_text.forward(text.sentence.clone() * keep);
        let cond = (c + e_t).reshape([b, 1, d]);
        let frames = self.pose_embedding.forward_rows(x_t);
        let pe = self.pe.clone().narrow(0, 0, n + 1).unsqueeze_dim::<3>(0);
        let mut z = Tensor::cat(vec![cond, frames], 1) + pe;

        let key_mask = frame_mask.filter(|_| self.mask_frames).map(|valid| {
            let cond_key = Tensor::<2, Bool>::from_data(
                TensorData::new(vec![true; b], [b, 1]),
                &valid.device(),
            );
            Tensor::cat(vec![cond_key, valid], 1).bool_not()
        });
        for layer in &self.layers {
            z = layer.forward(z, key_mask.clone());
        }
        self.pose_final.forward_rows(z.narrow(1, 1, n))
    }

    fn feature_dim(&self) -> usize {
        self.input_feats
    }

    fn max_frames(&self) -> usize {
        SINUSOID_ROWS - 1
    }
}
