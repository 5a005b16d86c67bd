//! [`AnyDenoiser`]: every architecture as one burn `Module` type, which the CLI, the training
//! loop and checkpoints hold whatever the config's architecture; on CPU backends it splits a
//! batch across worker threads ([`crate::batch_parallel`]) and it checks every call's shapes
//! before the forward.

use burn::module::Module;
use burn::tensor::{Bool, Int, Tensor};

use crate::batch_parallel::{camd_sharing_frames, chunk_ranges, denoise_in_chunks, DenoiseInputs};
use crate::camd::Camd;
use crate::denoiser::{Denoiser, TextCondition};
use crate::error::{ModelError, Result};
use crate::layers::sinusoid::SINUSOID_ROWS;
use crate::mdm::Mdm;

/// Any denoiser, as one burn module.
// One model per process: the size difference does not matter, and boxing would hide the
// variants from burn's Module derive.
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum AnyDenoiser {
    /// MDM.
    Mdm(Mdm),
    /// CAMD family.
    Camd(Camd),
}

impl AnyDenoiser {
    /// One call of the wrapped model on the whole batch.
    fn denoise_whole(&self, c: DenoiseInputs) -> Tensor<3> {
        let DenoiseInputs {
            x_t,
            timesteps,
            text,
            drop_condition,
            frame_mask,
        } = c;
        match self {
            AnyDenoiser::Mdm(m) => m.denoise(x_t, timesteps, &text, drop_condition, frame_mask),
            AnyDenoiser::Camd(m) => m.denoise(x_t, timesteps, &text, drop_condition, frame_mask),
        }
    }
}

/// On CPU backends a batch of B ≥ 2 clips is split across the worker threads
/// ([`crate::batch_parallel`]); elsewhere the wrapped model sees the whole batch.
impl Denoiser for AnyDenoiser {
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3> {
        let inputs = DenoiseInputs {
            x_t,
            timesteps,
            text: text.clone(),
            drop_condition,
            frame_mask,
        };
        let Some(ranges) = chunk_ranges(&inputs.x_t, rayon::current_num_threads()) else {
            return self.denoise_whole(inputs);
        };
        if let AnyDenoiser::Camd(m) = self {
            if let Some(out) = camd_sharing_frames(m, &inputs, &ranges) {
                return out;
            }
        }
        denoise_in_chunks(&inputs, &ranges, |c, _| self.denoise_whole(c))
    }

    fn feature_dim(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.feature_dim(),
            AnyDenoiser::Camd(m) => m.feature_dim(),
        }
    }

    fn max_frames(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.max_frames(),
            AnyDenoiser::Camd(m) => m.max_frames(),
        }
    }
}

impl AnyDenoiser {
    /// Width of the sentence and word embeddings the model reads (its `embed_text` input).
    pub fn text_dim(&self) -> usize {
        match self {
            AnyDenoiser::Mdm(m) => m.embed_text.weight.val().dims()[0],
            AnyDenoiser::Camd(m) => m.embed_text.weight.val().dims()[0],
        }
    }

    /// Checks the shapes and ranges of one [`Denoiser::denoise`] call before it is made, so a
    /// bad input is an error naming it instead of a tensor-op panic deep in the forward
    /// (issue #18): `x_t (B, N, F)` with 1 ≤ N ≤ max_frames and F = feature_dim, B timesteps in
    /// `0..`[`SINUSOID_ROWS`], a text condition of batch B and width `text_dim`, and an
    /// optional `(B, N)` frame mask.
    pub fn check_inputs(
        &self,
        x_t: [usize; 3],
        timesteps: &[i64],
        text: &TextCondition,
        frame_mask: Option<[usize; 2]>,
    ) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(ModelError::InvalidInput {
                name: name.into(),
                message,
            })
        };
        let [b, n, f] = x_t;
        if b == 0 || n == 0 || n > self.max_frames() || f != self.feature_dim() {
            return bad(
                "x_t",
                format!(
                    "shape {x_t:?}; expected (B ≥ 1, 1..={} frames, {} features)",
                    self.max_frames(),
                    self.feature_dim()
                ),
            );
        }
        if timesteps.len() != b {
            return bad(
                "timesteps",
                format!("{} values for a batch of {b}", timesteps.len()),
            );
        }
        if let Some(t) = timesteps
            .iter()
            .find(|t| !(0..SINUSOID_ROWS as i64).contains(t))
        {
            return bad("timesteps", format!("{t} is outside 0..{SINUSOID_ROWS}"));
        }
        let (sentence, words, word_mask) = (
            text.sentence.dims(),
            text.words.dims(),
            text.word_mask.dims(),
        );
        let d = self.text_dim();
        if sentence != [b, d] {
            return bad(
                "text_sentence",
                format!("shape {sentence:?}; expected [{b}, {d}]"),
            );
        }
        if words[0] != b || words[2] != d || words[1] == 0 || word_mask != [b, words[1]] {
            return bad(
                "text_words",
                format!("shape {words:?} with mask {word_mask:?}; expected [{b}, K ≥ 1, {d}] and [{b}, K]"),
            );
        }
        match frame_mask {
            Some(mask) if mask != [b, n] => {
                bad("frame_mask", format!("shape {mask:?}; expected [{b}, {n}]"))
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Arch, DenoiserSpec};

    #[test]
    fn bad_inputs_are_errors_before_the_forward() {
        let device = Default::default();
        let mut spec = DenoiserSpec::preset(Arch::Camd);
        spec.latent_dim = Some(32);
        spec.num_layers = Some(1);
        spec.ff_size = Some(64);
        spec.text_dim = Some(16);
        spec.num_frames = Some(40);
        let model = spec.resolve().unwrap().init(&device).unwrap();
        let text = |b: usize, k: usize, d: usize| TextCondition {
            sentence: Tensor::zeros([b, d], &device),
            words: Tensor::zeros([b, k, d], &device),
            word_mask: Tensor::<2, Int>::ones([b, k], &device).bool(),
        };
        let f = model.feature_dim();
        model
            .check_inputs([2, 40, f], &[0, 999], &text(2, 3, 16), None)
            .unwrap();
        let name_of = |r: Result<()>| match r {
            Err(ModelError::InvalidInput { name, .. }) => name,
            other => panic!("expected InvalidInput, got {other:?}"),
        };
        assert_eq!(
            name_of(model.check_inputs([2, 41, f], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 0, f], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f + 1], &[0, 1], &text(2, 3, 16), None)),
            "x_t"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, -1], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 5000], &text(2, 3, 16), None)),
            "timesteps"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(3, 3, 16), None)),
            "text_sentence"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(2, 3, 8), None)),
            "text_sentence"
        );
        assert_eq!(
            name_of(model.check_inputs([2, 40, f], &[0, 1], &text(2, 3, 16), Some([2, 39]))),
            "frame_mask"
        );
    }
}
