//! Classifier-free guidance (Ho & Salimans 2022; SemanticBoost §3.1, MDM's
//! `ClassifierFreeSampleModel`): x̂0 = u + s·(c − u), with c and u from ONE batched forward of 2B
//! samples whose second half has the condition dropped.
//!
//! [`GuidedDenoiser`] builds the doubled text condition and drop flags once; each sampler step
//! then only concatenates x_t with itself.

use burn::tensor::{Bool, Device, Int, Tensor};
use semboost_model::{Denoiser, TextCondition};

use semboost_motion::limits::MAX_GUIDANCE;

use crate::error::{DiffusionError, Result};
use crate::noise::{bool_tensor, int_tensor};

/// A denoiser bound to one text condition, optionally guided.
pub struct GuidedDenoiser<'a, M: Denoiser + ?Sized> {
    model: &'a M,
    batch: usize,
    scale: Option<f32>,
    /// B rows (unguided) or 2B rows `[text; text]` (guided).
    text: TextCondition,
    /// `[false × B]` or `[false × B, true × B]`.
    drop_condition: Tensor<1, Bool>,
    frame_mask: Option<Tensor<2, Bool>>,
    device: Device,
}

impl<'a, M: Denoiser + ?Sized> GuidedDenoiser<'a, M> {
    /// Binds `model` to `text` (batch B). `guidance_scale = None` runs the conditional model
    /// alone; `Some(s)` runs the 2B guided forward.
    ///
    /// # Shapes
    /// - `text`: batch B; `frame_mask`: optional `(B, N)`, `true` at valid frames
    pub fn new(
        model: &'a M,
        text: &TextCondition,
        guidance_scale: Option<f32>,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Result<Self> {
        let [batch, _] = text.sentence.dims();
        check_text_batch(text, batch)?;
        if let Some(mask) = &frame_mask {
            if mask.dims()[0] != batch {
                return Err(DiffusionError::shape(
                    "frame_mask",
                    format!("({batch}, N)"),
                    &mask.dims(),
                ));
            }
        }
        if let Some(s) = guidance_scale {
            if !s.is_finite() {
                return Err(DiffusionError::config(format!(
                    "guidance scale must be finite, got {s}"
                )));
            }
        }
        let device = text.sentence.device();
        let (text, drop_condition, frame_mask) = match guidance_scale {
            None => (
                text.clone(),
                bool_tensor(&vec![false; batch], &device),
                frame_mask,
            ),
            Some(_) => {
                let flags: Vec<bool> = (0..2 * batch).map(|i| i >= batch).collect();
                (
                    double_text(text),
                    bool_tensor(&flags, &device),
                    frame_mask.map(|m| Tensor::cat(vec![m.clone(), m], 0)),
                )
            }
        };
        Ok(Self {
            model,
            batch,
            scale: guidance_scale,
            text,
            drop_condition,
            frame_mask,
            device,
        })
    }

    /// Binds `model` to `text` with the condition dropped for every row: the unconditional
    /// model alone, one forward of B per step. DoubleTake's second take samples this way (the
    /// reference sets `uncond = 1` and guidance scale 0, i.e. x̂0 = u).
    ///
    /// # Shapes
    /// - `text`: batch B (its content is ignored); `frame_mask`: optional `(B, N)`
    pub fn unconditional(
        model: &'a M,
        text: &TextCondition,
        frame_mask: Option<Tensor<2, Bool>>,
    ) -> Result<Self> {
        let mut guided = Self::new(model, text, None, frame_mask)?;
        guided.drop_condition = bool_tensor(&vec![true; guided.batch], &guided.device);
        Ok(guided)
    }

    /// Batch size B of the motions this denoiser accepts.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The wrapped model.
    pub fn model(&self) -> &M {
        self.model
    }

    /// Guided x0 prediction at one shared model timestep.
    ///
    /// # Shapes
    /// - `x_t`: `(B, N, F)`; output `(B, N, F)`
    pub fn predict_x0(&self, x_t: Tensor<3>, model_timestep: usize) -> Tensor<3> {
        match self.scale {
            None => self.forward(x_t, model_timestep),
            Some(scale) => {
                let both = self.forward(Tensor::cat(vec![x_t.clone(), x_t], 0), model_timestep);
                let b = self.batch;
                let cond = both.clone().narrow(0, 0, b);
                let uncond = both.narrow(0, b, b);
                combine(cond, uncond, scale)
            }
        }
    }

    fn forward(&self, x: Tensor<3>, model_timestep: usize) -> Tensor<3> {
        let rows = x.dims()[0];
        let timesteps: Tensor<1, Int> = int_tensor(&vec![model_timestep; rows], &self.device);
        self.model.denoise(
            x,
            timesteps,
            &self.text,
            self.drop_condition.clone(),
            self.frame_mask.clone(),
        )
    }
}

/// u + s·(c − u).
pub fn combine(cond: Tensor<3>, uncond: Tensor<3>, scale: f32) -> Tensor<3> {
    uncond.clone() + (cond - uncond).mul_scalar(scale)
}

/// `[text; text]` along the batch axis.
pub fn double_text(text: &TextCondition) -> TextCondition {
    TextCondition {
        sentence: Tensor::cat(vec![text.sentence.clone(), text.sentence.clone()], 0),
        words: Tensor::cat(vec![text.words.clone(), text.words.clone()], 0),
        word_mask: Tensor::cat(vec![text.word_mask.clone(), text.word_mask.clone()], 0),
    }
}

fn check_text_batch(text: &TextCondition, batch: usize) -> Result<()> {
    if text.words.dims()[0] != batch {
        return Err(DiffusionError::shape(
            "text.words",
            format!("({batch}, K, Dw)"),
            &text.words.dims(),
        ));
    }
    if text.word_mask.dims()[0] != batch {
        return Err(DiffusionError::shape(
            "text.word_mask",
            format!("({batch}, K)"),
            &text.word_mask.dims(),
        ));
    }
    Ok(())
}

/// Rows `rows` of a text condition (e.g. the first B − 1 captions).
///
/// # Shapes
/// - `text`: batch B ≥ `rows.end`; output batch `rows.len()`
pub fn text_rows(text: &TextCondition, rows: std::ops::Range<usize>) -> TextCondition {
    let (start, len) = (rows.start, rows.len());
    TextCondition {
        sentence: text.sentence.clone().narrow(0, start, len),
        words: text.words.clone().narrow(0, start, len),
        word_mask: text.word_mask.clone().narrow(0, start, len),
    }
}

/// The scale a sampler runs with: `None` (the conditional model alone, one forward a step) at
/// exactly 1, where guidance `u + s·(c − u)` is `c`. The one place this rule is written.
pub fn guidance_scale(guidance: f32) -> Option<f32> {
    (guidance != 1.0).then_some(guidance)
}

/// What is wrong with a guidance scale a sampler is asked for, or `None`: it must lie within
/// 0..=[`MAX_GUIDANCE`] (NaN does not). The one place this range is checked; a
/// [`GuidedDenoiser`] built directly only needs a finite scale.
pub fn guidance_problem(guidance: f32) -> Option<String> {
    (!(0.0..=MAX_GUIDANCE).contains(&guidance))
        .then(|| format!("must be between 0 and {MAX_GUIDANCE}, got {guidance}"))
}
