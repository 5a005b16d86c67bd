//! Inpainting: a known motion imposed on the model's x̂0 at every denoising step, so the
//! sampler generates only what the mask leaves free (MDM §5, `p_mean_variance` in
//! motion-diffusion-model's `diffusion/gaussian_diffusion.py`: `model_output = model_output ·
//! ~mask + inpainted_motion · mask`; SemanticBoost's DoubleTake uses the same line with a soft
//! mask in [0, 1]). MDM does this for in-betweening (mask over frames) and body-part editing
//! (mask over feature columns); [`KeepMask`] builds both on the host.
//!
//! The noise is not masked (MDM's `SpacedDiffusion`); kept entries still come back exactly,
//! because the last step returns x̂0 itself (DDPM's posterior coefficient on x_t and DDIM's
//! direction term both vanish at t = 0).

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};

use crate::error::{DiffusionError, Result};

/// A known motion and how strongly each of its entries is imposed (1 = kept, 0 = generated).
#[derive(Clone, Debug)]
pub struct Inpainting {
    known: Tensor<3>,
    mask: Tensor<3>,
}

impl Inpainting {
    /// `known` and `mask` must have the same shape.
    ///
    /// # Shapes
    /// - `known`, `mask`: `(B, N, F)`, normalised features and weights in [0, 1]
    pub fn new(known: Tensor<3>, mask: Tensor<3>) -> Result<Self> {
        if known.dims() != mask.dims() {
            return Err(DiffusionError::shape(
                "inpainting mask",
                format!("{:?} like the known motion", known.dims()),
                &mask.dims(),
            ));
        }
        Ok(Self { known, mask })
    }

    /// From host rows: `known` and `mask` hold B·N·F values each, row-major.
    pub fn from_host(
        known: Vec<f32>,
        mask: Vec<f32>,
        shape: [usize; 3],
        device: &Device,
    ) -> Result<Self> {
        let n: usize = shape.iter().product();
        if known.len() != n || mask.len() != n {
            return Err(DiffusionError::shape(
                "inpainting",
                format!("{n} values for {shape:?}"),
                &[known.len(), mask.len()],
            ));
        }
        Self::new(
            Tensor::from_data(TensorData::new(known, shape), device),
            Tensor::from_data(TensorData::new(mask, shape), device),
        )
    }

    /// `(B, N, F)` of the known motion.
    pub fn dims(&self) -> [usize; 3] {
        self.known.dims()
    }

    /// x̂0 · (1 − m) + known · m.
    ///
    /// # Shapes
    /// - `x0`: `(B, N, F)` like the known motion; output the same
    pub fn apply(&self, x0: Tensor<3>) -> Tensor<3> {
        x0 * self.mask.clone().mul_scalar(-1.0).add_scalar(1.0)
            + self.known.clone() * self.mask.clone()
    }
}

/// Which entries of a `(frames, dim)` motion an edit keeps: kept frames (in-betweening) and kept
/// feature columns (body-part editing), as 0/1 weights.
#[derive(Clone, Debug, PartialEq)]
pub struct KeepMask {
    frames: usize,
    dim: usize,
    keep: Vec<bool>,
}

impl KeepMask {
    /// Keeps nothing.
    pub fn none(frames: usize, dim: usize) -> Self {
        Self {
            frames,
            dim,
            keep: vec![false; frames * dim],
        }
    }

    /// Also keeps every column of the frames in `ranges` (half-open, as Python slices); a range
    /// outside `0..frames` or empty is an error naming it.
    pub fn keep_frames(mut self, ranges: &[Range<usize>]) -> Result<Self> {
        for r in ranges {
            if r.start >= r.end || r.end > self.frames {
                return Err(DiffusionError::input(format!(
                    "keep range {}-{} is empty or outside the input's frames 0-{} (ranges are start-end with end excluded)",
                    r.start, r.end, self.frames
                )));
            }
            self.keep[r.start * self.dim..r.end * self.dim].fill(true);
        }
        Ok(self)
    }

    /// Also keeps the columns flagged in `columns` (`dim` flags) in every frame.
    pub fn keep_columns(mut self, columns: &[bool]) -> Result<Self> {
        if columns.len() != self.dim {
            return Err(DiffusionError::input(format!(
                "column mask has {} entries for {}-wide features",
                columns.len(),
                self.dim
            )));
        }
        for row in self.keep.chunks_exact_mut(self.dim) {
            for (k, c) in row.iter_mut().zip(columns) {
                *k |= *c;
            }
        }
        Ok(self)
    }

    /// Frames (rows) of the motion.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Feature width.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Whether entry (frame, column) is kept.
    pub fn is_kept(&self, frame: usize, column: usize) -> bool {
        self.keep[frame * self.dim + column]
    }

    /// How many entries are kept and how many are generated.
    pub fn counts(&self) -> (usize, usize) {
        let kept = self.keep.iter().filter(|k| **k).count();
        (kept, self.keep.len() - kept)
    }

    /// Errors when nothing is left to generate (every entry kept) or nothing is kept.
    pub fn check_useful(&self) -> Result<()> {
        match self.counts() {
            (_, 0) => Err(DiffusionError::input(
                "nothing left to generate: the kept frames and joints cover the whole input",
            )),
            (0, _) => Err(DiffusionError::input(
                "nothing is kept: give --keep-frames and/or --keep-joints",
            )),
            _ => Ok(()),
        }
    }

    /// The mask padded to `window` frames (padding generated, i.e. 0) as f32 weights.
    pub fn weights(&self, window: usize) -> Vec<f32> {
        let mut out = vec![0.0; window * self.dim];
        for (o, k) in out.iter_mut().zip(&self.keep) {
            *o = if *k { 1.0 } else { 0.0 };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_and_columns_combine_and_are_checked() {
        let mask = KeepMask::none(4, 3)
            .keep_frames(&[0..1])
            .unwrap()
            .keep_columns(&[false, true, false])
            .unwrap();
        assert!(mask.is_kept(0, 0) && mask.is_kept(2, 1) && !mask.is_kept(2, 2));
        assert_eq!(mask.counts(), (3 + 3, 6));
        assert!(mask.check_useful().is_ok());
        semboost_motion::assert_err!(KeepMask::none(4, 3).keep_frames(&[3..5]), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("keep range 3-5 is empty or outside the input's f"));
        semboost_motion::assert_err!(KeepMask::none(4, 3).keep_frames(&[2..2]), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("keep range 2-2 is empty or outside the input's f"));
        let all = KeepMask::none(4, 3).keep_frames(&[0..4]).unwrap();
        semboost_motion::assert_err!(all.check_useful(), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("nothing left to generate: the kept frames and jo"));
        semboost_motion::assert_err!(KeepMask::none(4, 3).check_useful(), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("nothing is kept: give --keep-frames and/or --kee"));
        assert_eq!(mask.weights(5).len(), 15);
    }
}
