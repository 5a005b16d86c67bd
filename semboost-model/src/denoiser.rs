//! The `Denoiser` plugin point (docs/design.md §Denoiser contract).
//!
//! The diffusion crate samples and trains through this trait only, so MDM, DEFE-only, SAD-only
//! and full CAMD are interchangeable by configuration.

use burn::tensor::{Bool, Int, Tensor};

/// The text condition a denoiser attends to, already encoded by a
/// [`TextEncoder`](crate::text) (CLIP, MiniLM or the learned encoder).
#[derive(Clone, Debug)]
pub struct TextCondition {
    /// Sentence embedding, `(B, Ds)`.
    pub sentence: Tensor<2>,
    /// Per-token embeddings, `(B, K, Dw)`.
    pub words: Tensor<3>,
    /// Valid-token mask, `(B, K)`, `true` where a token is real. Reference CAMD/NCAMD ignore it
    /// (they attend to all 77 CLIP rows, padding included); learned encoders use it.
    pub word_mask: Tensor<2, Bool>,
}

/// A network that predicts the clean motion x0 from a noised motion (x0 parameterisation,
/// paper §3.2).
pub trait Denoiser {
    /// Predicts x0.
    ///
    /// # Shapes
    /// - `x_t`: `(B, N, F)` noised motion, N ≤ [`Denoiser::max_frames`], F = [`Denoiser::feature_dim`]
    /// - `timesteps`: `(B)` integer diffusion steps
    /// - `text`: see [`TextCondition`], batch B
    /// - `drop_condition`: `(B)`, `true` where the text condition is dropped (classifier-free
    ///   guidance's unconditional branch and training-time condition dropout)
    /// - `frame_mask`: optional `(B, N)`, `true` at valid frames (MDM's `mask_frames`)
    /// - output: `(B, N, F)`
    fn denoise(
        &self,
        x_t: Tensor<3>,
        timesteps: Tensor<1, Int>,
        text: &TextCondition,
        drop_condition: Tensor<1, Bool>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Tensor<3>;

    /// Width F of the motion features this model reads and writes (263 or 269).
    fn feature_dim(&self) -> usize;

    /// Longest clip N the model accepts.
    fn max_frames(&self) -> usize;
}

impl TextCondition {
    /// Batch size B.
    pub fn batch(&self) -> usize {
        self.sentence.dims()[0]
    }

    /// Samples `rows` of the condition.
    pub fn rows(&self, rows: std::ops::Range<usize>) -> TextCondition {
        let (start, len) = (rows.start, rows.len());
        TextCondition {
            sentence: self.sentence.clone().narrow(0, start, len),
            words: self.words.clone().narrow(0, start, len),
            word_mask: self.word_mask.clone().narrow(0, start, len),
        }
    }

    /// Stacks two conditions along the batch axis (`self` first).
    pub fn concat_batch(&self, other: &TextCondition) -> TextCondition {
        TextCondition {
            sentence: Tensor::cat(vec![self.sentence.clone(), other.sentence.clone()], 0),
            words: Tensor::cat(vec![self.words.clone(), other.words.clone()], 0),
            word_mask: Tensor::cat(vec![self.word_mask.clone(), other.word_mask.clone()], 0),
        }
    }
}

/// The three x0 predictions of classifier-free guidance.
#[derive(Clone, Debug)]
pub struct GuidedPrediction {
    /// Text-conditioned x0 `(B, N, F)`.
    pub cond: Tensor<3>,
    /// Condition-dropped x0 `(B, N, F)`.
    pub uncond: Tensor<3>,
    /// `uncond + scale · (cond − uncond)` `(B, N, F)`.
    pub guided: Tensor<3>,
}

/// Classifier-free guidance from **one** batched forward of 2B samples (conditional half first,
/// then the dropped half), as MDM's `ClassifierFreeSampleModel` computes it.
///
/// # Shapes
/// - `x_t`: `(B, N, F)`, `timesteps`: `(B)`, `scale`: `(B)` per-sample guidance scale
/// - `frame_mask`: optional `(B, N)`
/// - output: three `(B, N, F)` tensors
pub fn denoise_guided<M: Denoiser + ?Sized>(
    model: &M,
    x_t: Tensor<3>,
    timesteps: Tensor<1, Int>,
    text: &TextCondition,
    scale: Tensor<1>,
    frame_mask: Option<Tensor<2, Bool>>,
) -> GuidedPrediction {
    let b = x_t.dims()[0];
    let device = x_t.device();
    let drop = Tensor::<1, Bool>::from_data(
        burn::tensor::TensorData::new([vec![false; b], vec![true; b]].concat(), [2 * b]),
        &device,
    );
    let out = model.denoise(
        Tensor::cat(vec![x_t.clone(), x_t], 0),
        Tensor::cat(vec![timesteps.clone(), timesteps], 0),
        &text.concat_batch(text),
        drop,
        frame_mask.map(|m| Tensor::cat(vec![m.clone(), m], 0)),
    );
    let cond = out.clone().narrow(0, 0, b);
    let uncond = out.narrow(0, b, b);
    let guided = uncond.clone() + (cond.clone() - uncond.clone()) * scale.reshape([b, 1, 1]);
    GuidedPrediction {
        cond,
        uncond,
        guided,
    }
}

/// Checks the shapes of a `denoise` call against the contract and the model, so callers with
/// untrusted input get an error instead of a backend panic. (Values are not read back: a
/// NaN check would cost a device sync per step.)
pub fn check_denoise_inputs<M: Denoiser + ?Sized>(
    model: &M,
    x_t: &Tensor<3>,
    timesteps: &Tensor<1, Int>,
    text: &TextCondition,
    drop_condition: &Tensor<1, Bool>,
    frame_mask: Option<&Tensor<2, Bool>>,
) -> crate::Result<()> {
    let bad = |name: &str, message: String| {
        Err(crate::ModelError::InvalidInput {
            name: name.into(),
            message,
        })
    };
    let [b, n, f] = x_t.dims();
    if f != model.feature_dim() {
        return bad(
            "x_t",
            format!("has {f} features, the model reads {}", model.feature_dim()),
        );
    }
    if n == 0 || n > model.max_frames() {
        return bad(
            "x_t",
            format!("has {n} frames, the model takes 1..={}", model.max_frames()),
        );
    }
    let batch_of = [
        ("timesteps", timesteps.dims()[0]),
        ("text.sentence", text.sentence.dims()[0]),
        ("text.words", text.words.dims()[0]),
        ("text.word_mask", text.word_mask.dims()[0]),
        ("drop_condition", drop_condition.dims()[0]),
    ];
    for (name, got) in batch_of {
        if got != b {
            return bad(name, format!("has batch {got}, x_t has {b}"));
        }
    }
    if text.word_mask.dims()[1] != text.words.dims()[1] {
        return bad("text.word_mask", "length differs from text.words".into());
    }
    if let Some(mask) = frame_mask {
        if mask.dims() != [b, n] {
            return bad(
                "frame_mask",
                format!("has shape {:?}, expected [{b}, {n}]", mask.dims()),
            );
        }
    }
    Ok(())
}
