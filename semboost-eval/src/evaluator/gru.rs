//! A one-layer bidirectional GRU with PyTorch's packed-sequence semantics (`nn.GRU(...,
//! batch_first=True, bidirectional=True)` fed a `pack_padded_sequence`), as the T2M
//! evaluator's text and motion encoders use it.
//!
//! Gates follow PyTorch, rows of `weight_ih`/`weight_hh` ordered `[r, z, n]`:
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
//! Packing means each sample has its own length L: the forward direction stops after step
//! L − 1 and the backward direction *starts* at step L − 1 from the initial state, so padding
//! never touches the final states. Both are realised by masking the update per sample.
//! Unlike `pack_padded_sequence(enforce_sorted=True)`, lengths need not be sorted.

use burn::module::{Module, Param};
use burn::tensor::activation::{sigmoid, tanh};
use burn::tensor::{Device, Tensor, TensorData};

use super::EvaluatorError;
use burn::config::Config;
use burn::nn::Initializer;

/// Sizes of a [`PackedBiGru`].
#[derive(Config, Debug)]
pub struct PackedBiGruConfig {
    /// Input width.
    pub d_input: usize,
    /// Hidden width H (per direction).
    pub d_hidden: usize,
}

/// One direction's weights, PyTorch layout.
#[derive(Module, Debug)]
pub struct GruDirection {
    /// `(3H, I)`, rows `[r, z, n]`.
    pub weight_ih: Param<Tensor<2>>,
    /// `(3H, H)`, rows `[r, z, n]`.
    pub weight_hh: Param<Tensor<2>>,
    /// `(3H)`.
    pub bias_ih: Param<Tensor<1>>,
    /// `(3H)`.
    pub bias_hh: Param<Tensor<1>>,
}

/// Bidirectional GRU over padded batches with per-sample lengths. `forward` and `reverse`
/// map to PyTorch's `*_l0` and `*_l0_reverse` tensors.
#[derive(Module, Debug)]
pub struct PackedBiGru {
    /// `weight_ih_l0`, `weight_hh_l0`, `bias_ih_l0`, `bias_hh_l0`.
    pub forward: GruDirection,
    /// The same with the `_reverse` suffix.
    pub reverse: GruDirection,
}

impl PackedBiGruConfig {
    /// PyTorch's default GRU init: U(−1/√H, 1/√H) for every weight and bias.
    pub fn init(&self, device: &Device) -> PackedBiGru {
        let bound = 1.0 / (self.d_hidden as f64).sqrt();
        let init = Initializer::Uniform {
            min: -bound,
            max: bound,
        };
        let (h3, i, h) = (3 * self.d_hidden, self.d_input, self.d_hidden);
        let direction = || GruDirection {
            weight_ih: init.init([h3, i], device),
            weight_hh: init.init([h3, h], device),
            bias_ih: init.init([h3], device),
            bias_hh: init.init([h3], device),
        };
        PackedBiGru {
            forward: direction(),
            reverse: direction(),
        }
    }
}

impl GruDirection {
    fn load(
        map: &mut super::TensorMap,
        prefix: &str,
        suffix: &str,
        d_input: usize,
        d_hidden: usize,
        device: &Device,
    ) -> Result<Self, EvaluatorError> {
        let h3 = 3 * d_hidden;
        Ok(Self {
            weight_ih: map.param(
                &format!("{prefix}.weight_ih_l0{suffix}"),
                [h3, d_input],
                device,
            )?,
            weight_hh: map.param(
                &format!("{prefix}.weight_hh_l0{suffix}"),
                [h3, d_hidden],
                device,
            )?,
            bias_ih: map.param(&format!("{prefix}.bias_ih_l0{suffix}"), [h3], device)?,
            bias_hh: map.param(&format!("{prefix}.bias_hh_l0{suffix}"), [h3], device)?,
        })
    }

    fn hidden_size(&self) -> usize {
        self.weight_hh.dims()[1]
    }

    /// Runs this direction over `steps` (in order), returning the final state.
    ///
    /// # Shapes
    /// - `inputs`: `(B, T, I)`; `valid`: `(B, T)` 1.0 at valid steps; `h0`: `(B, H)`
    /// - output: `(B, H)`
    fn run(
        &self,
        inputs: Tensor<3>,
        valid: &Tensor<2>,
        h0: Tensor<2>,
        steps: impl Iterator<Item = usize>,
    ) -> Tensor<2> {
        let [batch, time, d_in] = inputs.dims();
        let hidden = self.hidden_size();
        // Input projections for all steps in one matmul; only the recurrence is sequential.
        let gi = inputs
            .reshape([batch * time, d_in])
            .matmul(self.weight_ih.val().transpose())
            .add(self.bias_ih.val().unsqueeze_dim(0))
            .reshape([batch, time, 3 * hidden]);
        let w_hh = self.weight_hh.val().transpose();
        let b_hh = self.bias_hh.val().unsqueeze_dim::<2>(0);
        let mut h = h0;
        for t in steps {
            let gi_t: Tensor<2> = gi.clone().narrow(1, t, 1).reshape([batch, 3 * hidden]);
            let gh = h.clone().matmul(w_hh.clone()).add(b_hh.clone());
            let r = sigmoid(gi_t.clone().narrow(1, 0, hidden) + gh.clone().narrow(1, 0, hidden));
            let z = sigmoid(
                gi_t.clone().narrow(1, hidden, hidden) + gh.clone().narrow(1, hidden, hidden),
            );
            let n = tanh(gi_t.narrow(1, 2 * hidden, hidden) + r * gh.narrow(1, 2 * hidden, hidden));
            let h_new = n.clone() + z * (h.clone() - n);
            let m = valid.clone().narrow(1, t, 1);
            h = h.clone() + m * (h_new - h);
        }
        h
    }
}

impl PackedBiGru {
    /// Builds from PyTorch tensors `{prefix}.weight_ih_l0` … `{prefix}.bias_hh_l0_reverse`.
    pub fn load(
        map: &mut super::TensorMap,
        prefix: &str,
        d_input: usize,
        d_hidden: usize,
        device: &Device,
    ) -> Result<Self, EvaluatorError> {
        Ok(Self {
            forward: GruDirection::load(map, prefix, "", d_input, d_hidden, device)?,
            reverse: GruDirection::load(map, prefix, "_reverse", d_input, d_hidden, device)?,
        })
    }

    /// Hidden width per direction.
    pub fn hidden_size(&self) -> usize {
        self.forward.hidden_size()
    }

    /// Final states of both directions, concatenated `[h_fwd, h_bwd]` (PyTorch's
    /// `cat([h_n[0], h_n[1]], -1)`).
    ///
    /// # Shapes
    /// - `inputs`: `(B, T, I)` padded at the end; `lengths`: B values in `1..=T`
    /// - `h0`: `(2, B, H)`, forward state first
    /// - output: `(B, 2H)`
    ///
    /// # Errors
    /// A length of 0 or above T, or a length count other than B.
    pub fn forward(
        &self,
        inputs: Tensor<3>,
        lengths: &[usize],
        h0: Tensor<3>,
    ) -> Result<Tensor<2>, EvaluatorError> {
        let [batch, time, _] = inputs.dims();
        check_lengths(lengths, batch, time)?;
        let device = inputs.device();
        let valid = valid_mask(lengths, time, &device);
        let max_len = lengths.iter().copied().max().unwrap_or(0);
        let hidden = self.hidden_size();
        let h0_fwd: Tensor<2> = h0.clone().narrow(0, 0, 1).reshape([batch, hidden]);
        let h0_bwd: Tensor<2> = h0.narrow(0, 1, 1).reshape([batch, hidden]);
        let fwd = self.forward.run(inputs.clone(), &valid, h0_fwd, 0..max_len);
        let bwd = self.reverse.run(inputs, &valid, h0_bwd, (0..max_len).rev());
        Ok(Tensor::cat(vec![fwd, bwd], 1))
    }
}

fn check_lengths(lengths: &[usize], batch: usize, time: usize) -> Result<(), EvaluatorError> {
    if lengths.len() != batch {
        return Err(EvaluatorError::BadInput(format!(
            "{} lengths for a batch of {batch}",
            lengths.len()
        )));
    }
    if let Some(&bad) = lengths.iter().find(|&&l| l == 0 || l > time) {
        return Err(EvaluatorError::BadInput(format!(
            "sequence length {bad} outside 1..={time}"
        )));
    }
    Ok(())
}

/// `(B, T)` float mask, 1.0 where `t < lengths[b]`.
fn valid_mask(lengths: &[usize], time: usize, device: &Device) -> Tensor<2> {
    let data: Vec<f32> = lengths
        .iter()
        .flat_map(|&l| (0..time).map(move |t| if t < l { 1.0 } else { 0.0 }))
        .collect();
    Tensor::from_data(TensorData::new(data, [lengths.len(), time]), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_does_not_change_final_states() {
        let device = semboost_model::test_device();
        let gru = PackedBiGruConfig::new(3, 4).init(&device);
        let seq: Vec<f32> = (0..9).map(|i| (i as f32 * 0.37).sin()).collect();
        let short = Tensor::<3>::from_data(TensorData::new(seq.clone(), [1, 3, 3]), &device);
        let mut padded_data = seq;
        padded_data.extend([5.0f32; 6]);
        let padded = Tensor::<3>::from_data(TensorData::new(padded_data, [1, 5, 3]), &device);
        let h0 = Tensor::<3>::zeros([2, 1, 4], &device);
        let a = gru.forward(short, &[3], h0.clone()).unwrap();
        let b = gru.forward(padded, &[3], h0).unwrap();
        let diff: f32 = (a - b).abs().max().into_scalar();
        assert!(diff < 1e-6, "{diff}");
    }

    #[test]
    fn rejects_bad_lengths() {
        let device = semboost_model::test_device();
        let gru = PackedBiGruConfig::new(2, 2).init(&device);
        let x = Tensor::<3>::zeros([2, 3, 2], &device);
        let h0 = Tensor::<3>::zeros([2, 2, 2], &device);
        semboost_motion::assert_err!(gru.forward(x.clone(), &[3, 0], h0.clone()), Err(crate::evaluator::EvaluatorError::BadInput(m)) if m.contains("sequence length 0 outside 1..=3"));
        semboost_motion::assert_err!(gru.forward(x.clone(), &[4, 1], h0.clone()), Err(crate::evaluator::EvaluatorError::BadInput(m)) if m.contains("sequence length 4 outside 1..=3"));
        semboost_motion::assert_err!(gru.forward(x, &[3], h0), Err(crate::evaluator::EvaluatorError::BadInput(m)) if m.contains("1 lengths for a batch of 2"));
    }
}
