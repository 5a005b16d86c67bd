//! Parameter counts per component and analytic forward FLOPs (2 × multiply-adds of every
//! matmul/conv; element-wise ops are not counted), for `semboost model-info` and the benches.

use burn::module::Module;
use serde::Serialize;

use crate::any_denoiser::AnyDenoiser;
use crate::camd::{Camd, CamdConfig, FrameEncoder, TimeTextFusion};
use crate::config::DenoiserConfig;
use crate::layers::feed_forward::FeedForwardConfig;
use crate::layers::RefinedLayer;
use crate::mdm::{Mdm, MdmConfig};

/// Parameter counts of a model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ParamReport {
    /// Every stored parameter.
    pub total: usize,
    /// Fixed tables stored as parameters (RoPE `freqs_cis`), not trained.
    pub fixed: usize,
    /// `total - fixed`.
    pub trainable: usize,
    /// Per component (reference names), in forward order.
    pub components: Vec<(String, usize)>,
}

fn rope_params(layers: &[RefinedLayer]) -> usize {
    layers
        .iter()
        .filter_map(|l| l.freqs_cis.as_ref())
        .map(|t| t.shape().num_elements())
        .sum()
}

fn camd_components(m: &Camd) -> Vec<(String, usize)> {
    let mut c = vec![(
        "input_process.poseEmbedding".into(),
        m.pose_embedding.num_params(),
    )];
    if let Some(defe) = &m.defe {
        c.push(("code_full".into(), defe.code_full.num_params()));
        c.push((
            "encode_compress".into(),
            defe.fusion.num_params() + defe.compress.num_params(),
        ));
    }
    c.push(("embed_timestep".into(), m.embed_timestep.num_params()));
    c.push(("embed_text".into(), m.embed_text.num_params()));
    if let Some(cc) = &m.condition_compress {
        c.push(("condition_compress".into(), cc.num_params()));
    }
    c.push(("seqTransEncoder".into(), m.decoder.num_params()));
    c.push(("output_process.poseFinal".into(), m.pose_final.num_params()));
    c
}

fn mdm_components(m: &Mdm) -> Vec<(String, usize)> {
    vec![
        (
            "input_process.poseEmbedding".into(),
            m.pose_embedding.num_params(),
        ),
        ("embed_timestep".into(), m.embed_timestep.num_params()),
        ("embed_text".into(), m.embed_text.num_params()),
        (
            "seqTransEncoder".into(),
            m.layers.iter().map(|l| l.num_params()).sum(),
        ),
        ("output_process.poseFinal".into(), m.pose_final.num_params()),
    ]
}

/// Counts the parameters of a model.
pub fn param_report(model: &AnyDenoiser) -> ParamReport {
    let (total, fixed, components) = match model {
        AnyDenoiser::Mdm(m) => (m.num_params(), 0, mdm_components(m)),
        AnyDenoiser::Camd(m) => {
            let mut fixed = rope_params(&m.decoder.layers);
            if let Some(d) = &m.defe {
                fixed += rope_params(std::slice::from_ref(&d.fusion));
            }
            (m.num_params(), fixed, camd_components(m))
        }
    };
    ParamReport {
        total,
        fixed,
        trainable: total - fixed,
        components,
    }
}

/// FLOPs of one pre-norm layer of width `w` over `s` tokens, optionally cross-attending to
/// `k` memory rows of the same width.
fn refined_layer_flops(w: f64, s: f64, k: Option<f64>, hidden: f64, swiglu: bool) -> f64 {
    let self_attn = 2.0 * s * w * w * 4.0 + 2.0 * 2.0 * s * s * w;
    let cross = k.map_or(0.0, |k| {
        2.0 * s * w * w * 2.0 + 2.0 * k * w * w * 2.0 + 2.0 * 2.0 * s * k * w
    });
    let ffn = 2.0 * s * w * hidden * if swiglu { 3.0 } else { 2.0 };
    self_attn + cross + ffn
}

fn mdm_flops(c: &MdmConfig, frames: f64) -> f64 {
    let (d, f, ff) = (c.latent_dim as f64, c.input_feats as f64, c.ff_size as f64);
    let s = frames + 1.0;
    let layer =
        2.0 * s * d * 3.0 * d + 2.0 * 2.0 * s * s * d + 2.0 * s * d * d + 2.0 * 2.0 * s * d * ff;
    let io = 2.0 * frames * f * d * 2.0 + 2.0 * c.text_dim as f64 * d + 2.0 * 2.0 * d * d;
    io + c.num_layers as f64 * layer
}

fn camd_flops(c: &CamdConfig, frames: f64, words: f64) -> f64 {
    let (d, f) = (c.latent_dim as f64, c.input_feats as f64);
    let n = (c.num_frames as f64).max(frames);
    let ffc = FeedForwardConfig::new(c.latent_dim, c.ff_size, c.feed_forward);
    let hidden = ffc.hidden() as f64;
    let swiglu = matches!(c.feed_forward, crate::layers::FeedForwardKind::Swiglu);
    let mut total = 2.0 * n * f * d + 2.0 * frames * d * f + 2.0 * 2.0 * d * d;
    if c.frame_encoder == FrameEncoder::Defe {
        let mut len = (n / 2.0).ceil();
        total += 2.0 * len * f * 3.0 * d;
        for _ in 0..c.conv_down_blocks {
            len = (len / 2.0).ceil();
            total += 2.0 * len * d * d * (3.0 + 3.0 + 1.0);
        }
        total += refined_layer_flops(2.0 * d, n, None, hidden, swiglu) + 2.0 * n * 2.0 * d * d;
    }
    let rows = if c.cross_attention { 1.0 + words } else { 1.0 };
    total += 2.0 * rows * c.text_dim as f64 * d;
    if c.fusion == TimeTextFusion::Layer {
        total +=
            refined_layer_flops(2.0 * d, rows, None, hidden, swiglu) + 2.0 * rows * 2.0 * d * d;
    }
    let mem = c.cross_attention.then_some(words);
    total + c.num_layers as f64 * refined_layer_flops(d, n + 1.0, mem, hidden, swiglu)
}

/// Analytic FLOPs of one `denoise` call on `batch` clips of `frames` frames with `words` word
/// tokens.
pub fn forward_flops(config: &DenoiserConfig, batch: usize, frames: usize, words: usize) -> f64 {
    let per_sample = match config {
        DenoiserConfig::Mdm(c) => mdm_flops(c, frames as f64),
        DenoiserConfig::Camd(c) => camd_flops(c, frames as f64, words as f64),
    };
    batch as f64 * per_sample
}

/// FLOPs of one `(m, k) × (k, n)` matmul.
pub fn matmul_flops(m: usize, k: usize, n: usize) -> f64 {
    2.0 * m as f64 * k as f64 * n as f64
}

/// Backward ≈ twice the forward (gradients of inputs and of weights): the usual 3× rule.
pub const TRAIN_STEP_FORWARD_MULTIPLE: f64 = 3.0;

/// Analytic FLOPs of one training step (forward + backward) on `batch` clips; the optimiser's
/// element-wise update is not counted.
pub fn train_step_flops(config: &DenoiserConfig, batch: usize, frames: usize, words: usize) -> f64 {
    TRAIN_STEP_FORWARD_MULTIPLE * forward_flops(config, batch, frames, words)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DenoiserSpec;
    use crate::Arch;

    fn paper(arch: Arch) -> DenoiserConfig {
        DenoiserSpec::preset(arch).resolve().expect("preset")
    }

    #[test]
    fn matmul_counts_two_flops_per_multiply_add() {
        assert_eq!(matmul_flops(2, 3, 4), 48.0);
    }

    /// Paper-size camd (D 512, 8 layers, ff 1024 → SwiGLU 768, F 269, 196 frames, 77 words),
    /// counted by hand layer by layer, per clip.
    #[test]
    fn camd_forward_flops_match_hand_count() {
        let (d, f, n, k, h) = (512.0, 269.0, 196.0, 77.0, 768.0);
        let s = n + 1.0;
        // poseEmbedding on 196 frames, poseFinal on 196 frames, time MLP.
        let io = 2.0 * n * f * d * 2.0 + 2.0 * 2.0 * d * d;
        // Conv stack 196→98 (F→D, k3), then 6 × [k3 s2, k3, k1] at 49, 25, 13, 7, 4, 2.
        let conv = 2.0 * 98.0 * f * 3.0 * d
            + [49.0, 25.0, 13.0, 7.0, 4.0, 2.0]
                .iter()
                .map(|l| 2.0 * l * d * d * 7.0)
                .sum::<f64>();
        // 2D-wide fusion layer: 4 projections, scores + values, SwiGLU; then 2D → D.
        let w = 2.0 * d;
        let fusion = 8.0 * n * w * w + 4.0 * n * n * w + 6.0 * n * w * h + 2.0 * n * w * d;
        // embed_text on 78 rows.
        let text = 2.0 * 78.0 * 512.0 * d;
        // One SAD layer: self-attention, cross-attention (q, o on 197 rows; k, v on 77), SwiGLU.
        let sad = 8.0 * s * d * d
            + 4.0 * s * s * d
            + 4.0 * s * d * d
            + 4.0 * k * d * d
            + 4.0 * s * k * d
            + 6.0 * s * d * h;
        let hand = io + conv + fusion + text + 8.0 * sad;
        let ours = forward_flops(&paper(Arch::Camd), 1, 196, 77);
        assert!((ours - hand).abs() < 1e-6 * hand, "{ours} vs {hand}");
        assert_eq!(forward_flops(&paper(Arch::Camd), 2, 196, 77), 2.0 * ours);
        assert_eq!(train_step_flops(&paper(Arch::Camd), 2, 196, 77), 6.0 * ours);
    }

    /// Paper-size MDM (post-norm, packed qkv, GELU MLP ff 1024, F 263), per clip.
    #[test]
    fn mdm_forward_flops_match_hand_count() {
        let (d, f, n, ff) = (512.0, 263.0, 196.0, 1024.0);
        let s = n + 1.0;
        let layer = 6.0 * s * d * d + 4.0 * s * s * d + 2.0 * s * d * d + 4.0 * s * d * ff;
        let hand = 4.0 * n * f * d + 2.0 * 512.0 * d + 4.0 * d * d + 8.0 * layer;
        let ours = forward_flops(&paper(Arch::Mdm), 1, 196, 77);
        assert!((ours - hand).abs() < 1e-6 * hand, "{ours} vs {hand}");
    }
}

#[cfg(test)]
mod estimate_tests {
    use super::*;
    use crate::config::{Arch, DenoiserSpec};
    use crate::finite_weights::non_finite_param;

    /// The bound holds (and is not absurdly loose) for every preset and a small custom model.
    #[test]
    fn a_nan_weight_is_found_and_named() {
        use burn::module::Param;
        let device = Default::default();
        let config = DenoiserSpec::preset(Arch::Mdm).resolve().unwrap();
        let DenoiserConfig::Mdm(mut c) = config else {
            unreachable!()
        };
        c.latent_dim = 16;
        c.num_layers = 1;
        c.ff_size = 32;
        let mut model = c.init(&device);
        assert_eq!(non_finite_param(&model), None);
        let [i, o] = model.pose_final.weight.val().dims();
        let mut values = vec![0.5f32; i * o];
        values[3] = f32::NAN;
        model.pose_final.weight = Param::from_tensor(burn::tensor::Tensor::from_data(
            burn::tensor::TensorData::new(values, [i, o]),
            &device,
        ));
        let found = non_finite_param(&model).expect("the NaN is found");
        assert!(found.contains("pose_final"), "{found}");
    }

    #[test]
    fn estimate_bounds_the_real_count() {
        let device = Default::default();
        let mut specs: Vec<DenoiserSpec> = [
            Arch::Mdm,
            Arch::DefeOnly,
            Arch::SadOnly,
            Arch::Camd,
            Arch::Ncamd,
        ]
        .into_iter()
        .map(DenoiserSpec::preset)
        .collect();
        let mut small = DenoiserSpec::preset(Arch::Camd);
        small.latent_dim = Some(64);
        small.num_layers = Some(2);
        small.ff_size = Some(128);
        small.input_feats = Some(263);
        specs.push(small);
        for spec in specs {
            let config = spec.resolve().unwrap();
            let real = param_report(&config.init(&device).unwrap()).total as f64;
            let estimate = config.estimated_params();
            assert!(
                estimate >= real && estimate <= 8.0 * real,
                "{:?}: estimate {estimate} vs real {real}",
                spec.arch
            );
        }
    }
}
