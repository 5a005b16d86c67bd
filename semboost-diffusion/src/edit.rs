//! Motion editing with a checkpoint (MDM §5, motion-diffusion-model's `sample/edit.py`):
//! **in-betweening** keeps given frames and generates the rest, **body-part editing** keeps
//! some joints' feature columns (e.g. MDM's `HML_LOWER_BODY_MASK`, built by
//! [`semboost_motion::features::JointSet`]) and regenerates the others from the text. Both
//! are one [`KeepMask`] imposed on x̂0 at every step ([`crate::inpaint`]); they combine freely.
//!
//! As in `edit.py` the sample spans the model's window with a frame mask, the known motion is
//! normalised with the checkpoint's Mean/Std, and the kept entries of the result are the
//! input's (imposed once more after the last step, so they match to float round-off of the
//! normalisation).

use std::ops::{ControlFlow, Range};

use semboost_model::{Denoiser, TextCondition};

use crate::constraint::{Constraints, X0Constraint};
use crate::error::{DiffusionError, Result};
use crate::guidance::GuidedDenoiser;
use crate::host::{frame_mask, read_back};
use crate::inpaint::{Inpainting, KeepMask};
use crate::noise::SeededRng;
use crate::sampler::{SampleProgress, Sampler};

/// Most keep ranges one edit takes.
pub const MAX_KEEP_RANGES: usize = 256;

/// Parses `0-40,100-120` into half-open frame ranges (`a-b` keeps frames a ≤ t < b, as Python
/// slices; a single `a` keeps frame a).
pub fn parse_frame_ranges(text: &str) -> Result<Vec<Range<usize>>> {
    let items: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if items.is_empty() || items.len() > MAX_KEEP_RANGES {
        return Err(DiffusionError::input(format!(
            "--keep-frames needs 1..={MAX_KEEP_RANGES} ranges like 0-40,100-120, got {text:?}"
        )));
    }
    items.into_iter().map(parse_range).collect()
}

fn parse_range(item: &str) -> Result<Range<usize>> {
    let bad = || {
        DiffusionError::input(format!(
            "keep range {item:?} is not START-END (frames, END excluded, START < END)"
        ))
    };
    let number = |s: &str| s.trim().parse::<usize>().map_err(|_| bad());
    let range = match item.split_once('-') {
        Some((a, b)) => number(a)?..number(b)?,
        None => {
            let a = number(item)?;
            a..a + 1
        }
    };
    if range.start >= range.end {
        return Err(bad());
    }
    Ok(range)
}

/// Inpainted sampling on any denoiser: `known` holds the normalised `keep.frames() × F` input;
/// returns the edited rows (same size), kept entries equal to `known`. `also` is imposed after
/// the inpainting at every step (an edit's [`crate::RootPath`]), on `(1, window, F)` samples.
///
/// # Shapes
/// - `text`: batch 1; `known`: T·F values; output T·F values
pub fn edit_sample<M: Denoiser + ?Sized>(
    model: &M,
    sampler: &Sampler,
    text: &TextCondition,
    known: &[f32],
    keep: &KeepMask,
    also: Option<&dyn X0Constraint>,
    progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
) -> Result<Vec<f32>> {
    let (frames, dim, window) = (keep.frames(), keep.dim(), model.max_frames());
    if known.len() != frames * dim || dim != model.feature_dim() || frames > window {
        return Err(DiffusionError::shape(
            "edit input",
            format!("T ≤ {window} rows of {} values", model.feature_dim()),
            &[frames, dim, known.len()],
        ));
    }
    let device = text.sentence.device();
    let mut padded = known.to_vec();
    padded.resize(window * dim, 0.0);
    let shape = [1, window, dim];
    let inpaint = Inpainting::from_host(padded, keep.weights(window), shape, &device)?;
    let mask = frame_mask(&[frames], window, &device);
    let guided = GuidedDenoiser::new(model, text, sampler.config().guidance_scale, Some(mask))?;
    let mut rng = SeededRng::new(sampler.config().seed);
    let x_end = rng.normal(shape, &device);
    let constraints = Constraints::new(std::iter::once(&inpaint as &dyn X0Constraint).chain(also))?;
    let x = sampler.sample_loop(
        &guided,
        x_end,
        &mut rng,
        Some(&constraints),
        &mut |x| x,
        progress,
    )?;
    let mut rows = read_back(constraints.impose(x)?)?;
    rows.truncate(frames * dim);
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_ranges() {
        assert_eq!(
            parse_frame_ranges("0-40, 100-120").unwrap(),
            vec![0..40, 100..120]
        );
        assert_eq!(parse_frame_ranges("7").unwrap(), vec![7..8]);
        semboost_motion::assert_err!(parse_frame_ranges(""), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("--keep-frames needs 1..=256 ranges like 0-40,100"));
        semboost_motion::assert_err!(parse_frame_ranges("40-10"), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("\"40-10\" is not START-END"));
        semboost_motion::assert_err!(parse_frame_ranges("a-b"), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("\"a-b\" is not START-END"));
        semboost_motion::assert_err!(parse_frame_ranges("-5-3"), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("\"-5-3\" is not START-END"));
    }
}
