//! The global-motion conv encoder of DEFE (paper §3.2, SemanticBoost `Encode_Full.py`,
//! `code_full`): `Conv(F→D, k3, s2, p1) → act`, then `down_blocks ×
//! [Conv(D→D, k3, s2, p1) → act → ResConv1DBlock]`, then a max over the remaining time steps.
//! With 196 frames the lengths are 196→98→49→25→13→7→4→2 (each conv gives ceil(L/2)).

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::PaddingConfig1d;
use burn::tensor::module::conv1d;
use burn::tensor::ops::{ConvOptions, PadMode};
use burn::tensor::{Device, Tensor};

use crate::layers::{Activation, Norm, NormConfig, NormKind};

/// Configuration of a [`ConvEncoder`].
#[derive(Config, Debug)]
pub struct ConvEncoderConfig {
    /// Input channels (motion features F).
    pub input_feats: usize,
    /// Output channels D.
    pub latent_dim: usize,
    /// Number of `[conv, act, ResConv1DBlock]` stages after the first conv (6 in the reference).
    #[config(default = 6)]
    pub down_blocks: usize,
    /// Whether the convs have biases (`camd`: no, `ncamd`: yes).
    pub bias: bool,
    /// Norm of the residual blocks (`camd`: RMSNorm, `ncamd`: LayerNorm).
    pub norm: NormKind,
    /// Norm epsilon of the residual blocks (`camd`: 1e-6, `ncamd`: 1e-5).
    pub norm_eps: f64,
    /// Activation (`camd`: SiLU, `ncamd`: ReLU).
    pub activation: Activation,
}

impl ConvEncoderConfig {
    fn conv(&self, c_in: usize, c_out: usize, kernel: usize, stride: usize) -> Conv1dConfig {
        let pad = kernel / 2;
        Conv1dConfig::new(c_in, c_out, kernel)
            .with_stride(stride)
            .with_padding(PaddingConfig1d::Explicit(pad, pad))
            .with_bias(self.bias)
    }

    /// Builds the module.
    pub fn init(&self, device: &Device) -> ConvEncoder {
        let d = self.latent_dim;
        let norm = NormConfig::new(d, self.norm, self.norm_eps);
        let blocks = (0..self.down_blocks)
            .map(|_| DownBlock {
                conv: self.conv(d, d, 3, 2).init(device),
                res: ResConvBlock {
                    conv1: self.conv(d, d, 3, 1).init(device),
                    conv2: self.conv(d, d, 1, 1).init(device),
                    norm1: norm.init(device),
                    norm2: norm.init(device),
                    activation: self.activation,
                },
            })
            .collect();
        ConvEncoder {
            first: self.conv(self.input_feats, d, 3, 2).init(device),
            blocks,
            activation: self.activation,
        }
    }
}

/// `ResConv1DBlock(h) = act(norm2(conv2_k1(act(norm1(conv1_k3(h)))))) + h`, norms over channels.
/// Checkpoint names `conv1`, `conv2`, `norm1`, `norm2`.
#[derive(Module, Debug)]
pub struct ResConvBlock {
    /// Kernel-3 conv.
    pub conv1: Conv1d,
    /// Kernel-1 conv.
    pub conv2: Conv1d,
    /// Norm after conv1.
    pub norm1: Norm,
    /// Norm after conv2.
    pub norm2: Norm,
    /// Activation.
    #[module(skip)]
    pub activation: Activation,
}

/// `conv.forward(x)`, with the zero padding written into the input first.
///
/// Same numbers as the padded conv, but burn-flex runs an unpadded 1D conv as one GEMM per
/// kernel tap straight on the strided input, while a padded one goes through im2col: the DEFE
/// encoder's short sequences (98 → 2 steps) spent about 3× their GEMM time there. In training on
/// burn-flex the unpadded conv is one op with GEMM backwards ([`crate::fused::conv1d`]).
///
/// # Shapes
/// - `x`: `(B, C_in, L)`
/// - output: `(B, C_out, L_out)`
fn conv_prepadded(conv: &Conv1d, x: Tensor<3>) -> Tensor<3> {
    let (left, right) = match conv.padding {
        PaddingConfig1d::Explicit(left, right) => (left, right),
        PaddingConfig1d::Valid => (0, 0),
        _ => return conv.forward(x),
    };
    let x = if left + right > 0 {
        x.pad([(left, right)], PadMode::Constant(0.0))
    } else {
        x
    };
    let (weight, bias) = (conv.weight.val(), conv.bias.as_ref().map(|bias| bias.val()));
    #[cfg(feature = "flex")]
    if conv.dilation == 1 && conv.groups == 1 {
        if let Some(y) = crate::fused::conv1d(&x, &weight, bias.as_ref(), conv.stride) {
            return y;
        }
    }
    let options = ConvOptions::new([conv.stride], [0], [conv.dilation], conv.groups);
    conv1d(x, weight, bias, options)
}

/// Normalises a channels-first tensor over its channels at each time step.
fn norm_channels(norm: &Norm, x: Tensor<3>) -> Tensor<3> {
    norm.forward(x.swap_dims(1, 2)).swap_dims(1, 2)
}

impl ResConvBlock {
    /// # Shapes
    /// - input: `(B, D, L)`
    /// - output: `(B, D, L)`
    pub fn forward(&self, h: Tensor<3>) -> Tensor<3> {
        let act = self.activation;
        let u = act.forward(norm_channels(
            &self.norm1,
            conv_prepadded(&self.conv1, h.clone()),
        ));
        let u = act.forward(norm_channels(&self.norm2, conv_prepadded(&self.conv2, u)));
        u + h
    }
}

/// One downsampling stage `conv(s2) → act → ResConv1DBlock`.
#[derive(Module, Debug)]
pub struct DownBlock {
    /// Stride-2 conv.
    pub conv: Conv1d,
    /// Residual block.
    pub res: ResConvBlock,
}

/// The `code_full` stack. Checkpoint names: `first` = `code_full.layers.0`, `blocks[i].conv` =
/// `code_full.layers.{2+3i}`, `blocks[i].res` = `code_full.layers.{4+3i}` (the activations at
/// the other indices have no parameters).
#[derive(Module, Debug)]
pub struct ConvEncoder {
    /// First conv F → D.
    pub first: Conv1d,
    /// Downsampling stages.
    pub blocks: Vec<DownBlock>,
    /// Activation.
    #[module(skip)]
    pub activation: Activation,
}

impl ConvEncoder {
    /// Global motion token.
    ///
    /// # Shapes
    /// - `x`: `(B, N, F)` (frames first; transposed to channels-first inside)
    /// - output: `(B, D)`
    pub fn forward(&self, x: Tensor<3>) -> Tensor<2> {
        let act = self.activation;
        let mut h = act.forward(conv_prepadded(&self.first, x.swap_dims(1, 2)));
        for block in &self.blocks {
            h = block
                .res
                .forward(act.forward(conv_prepadded(&block.conv, h)));
        }
        // Max-pool over time (a mean differs by ~0.5 from the reference).
        h.max_dim(2).squeeze_dim::<2>(2)
    }
}

/// Checkpoint index of `blocks[i].conv` inside `code_full.layers`.
pub fn down_conv_index(i: usize) -> usize {
    2 + 3 * i
}

/// Checkpoint index of `blocks[i].res` inside `code_full.layers`.
pub fn res_block_index(i: usize) -> usize {
    4 + 3 * i
}
