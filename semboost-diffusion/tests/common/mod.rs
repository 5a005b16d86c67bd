//! Tiny denoisers for the tests, so they do not depend on the real networks.
#![allow(dead_code)]

pub mod demo;

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};
use semboost_model::{Denoiser, TextCondition};

/// The `[model]` table of a tiny CAMD (D 32, one layer, a 40-frame window) for config tests.
pub const TINY_CAMD_MODEL: &str = r#"[model]
arch = "camd"
latent_dim = 32
num_layers = 1
num_heads = 2
ff_size = 64
num_frames = 40
conv_down_blocks = 2
"#;

/// Sentence width of the test text condition.
pub const TEXT_DIM: usize = 4;
/// Word rows of the test text condition.
pub const WORDS: usize = 3;

/// [`ToyDenoiser`] settings.
#[derive(Config, Debug)]
pub struct ToyDenoiserConfig {
    /// Motion features F.
    pub features: usize,
    /// Longest clip.
    #[config(default = 64)]
    pub max_frames: usize,
    /// Diffusion steps T (to scale the timestep input).
    #[config(default = 1000)]
    pub steps: usize,
}

impl ToyDenoiserConfig {
    /// Weights from burn's initialiser, drawn from the backend's process-wide random stream.
    pub fn init(&self, device: &Device) -> ToyDenoiser {
        ToyDenoiser {
            motion: LinearConfig::new(self.features, self.features).init(device),
            time: LinearConfig::new(1, self.features).init(device),
            text: LinearConfig::new(TEXT_DIM, self.features).init(device),
            features: self.features,
            max_frames: self.max_frames,
            steps: self.steps,
        }
    }

    /// The same model with the same uniform ranges as [`Self::init`], drawn from a stream of
    /// its own. The backend's random stream is shared by every test of a process and seeded
    /// from entropy, so tests that compare two training runs number by number start from
    /// weights that no earlier test and no other process can change.
    pub fn init_seeded(&self, seed: u64, device: &Device) -> ToyDenoiser {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        ToyDenoiser {
            motion: seeded_linear(self.features, self.features, &mut rng, device),
            time: seeded_linear(1, self.features, &mut rng, device),
            text: seeded_linear(TEXT_DIM, self.features, &mut rng, device),
            features: self.features,
            max_frames: self.max_frames,
            steps: self.steps,
        }
    }
}

/// A linear layer drawn from U(−k, k), k = 1/√d_input, burn's default range for [`Linear`].
fn seeded_linear(
    d_input: usize,
    d_output: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
    device: &Device,
) -> Linear {
    let k = (1.0 / d_input as f64).sqrt() as f32;
    let mut draw = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| rand::Rng::random_range(rng, -k..k))
            .collect()
    };
    let weight = TensorData::new(draw(d_input * d_output), [d_input, d_output]);
    let bias = TensorData::new(draw(d_output), [d_output]);
    Linear {
        weight: Param::from_tensor(Tensor::from_data(weight, device)),
        bias: Some(Param::from_tensor(Tensor::from_data(bias, device))),
    }
}

/// x̂0 = W x_t + time(t/T) + (1 − drop)·text(sentence): linear in everything, conditioned.
#[derive(Module, Debug)]
pub struct ToyDenoiser {
    motion: Linear,
    time: Linear,
    text: Linear,
    features: usize,
    max_frames: usize,
    steps: usize,
}

impl Denoiser for ToyDenoiser {
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        _frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let [b, _, f] = x_t.dims();
        let t = timesteps
            .float()
            .div_scalar(self.steps as f32)
            .reshape([b, 1]);
        let keep = drop_condition.bool_not().float().reshape([b, 1]);
        let cond = self.text.forward(text.sentence.clone()) * keep;
        let bias = (self.time.forward(t) + cond).reshape([b, 1, f]);
        self.motion.forward(x_t) + bias
    }

    fn feature_dim(&self) -> usize {
        self.features
    }

    fn max_frames(&self) -> usize {
        self.max_frames
    }
}

/// Always predicts the same x0 (the exact-posterior case of the closed forms).
pub struct OracleDenoiser {
    pub x0: Tensor<3>,
}

impl Denoiser for OracleDenoiser {
    fn denoise(
        &self,
        x_t: Tensor<3>,
        _timesteps: Tensor<1, Int>,
        _text: &TextCondition,
        _drop_condition: Tensor<1, Bool>,
        _frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        // A guided call has 2B rows: both halves see the same oracle.
        let reps = x_t.dims()[0] / self.x0.dims()[0];
        self.x0.clone().repeat_dim(0, reps)
    }

    fn feature_dim(&self) -> usize {
        self.x0.dims()[2]
    }

    fn max_frames(&self) -> usize {
        self.x0.dims()[1]
    }
}

/// A deterministic text condition of batch `b`.
pub fn text_condition(b: usize, device: &Device) -> TextCondition {
    let sentence: Vec<f32> = (0..b * TEXT_DIM)
        .map(|i| ((i * 7 % 11) as f32 - 5.0) / 5.0)
        .collect();
    let words: Vec<f32> = (0..b * WORDS * TEXT_DIM)
        .map(|i| (i % 5) as f32 / 5.0)
        .collect();
    TextCondition {
        sentence: Tensor::from_data(TensorData::new(sentence, [b, TEXT_DIM]), device),
        words: Tensor::from_data(TensorData::new(words, [b, WORDS, TEXT_DIM]), device),
        word_mask: Tensor::from_data(TensorData::new(vec![true; b * WORDS], [b, WORDS]), device),
    }
}

pub fn to_vec(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

pub fn max_abs_diff(a: Tensor<3>, b: Tensor<3>) -> f32 {
    (a - b).abs().max().into_scalar::<f32>()
}
