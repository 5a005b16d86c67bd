//! Batch-parallel inference on CPU backends: a denoiser call on B ≥ 2 clips is split into one
//! chunk per worker thread, the chunks run concurrently, and the outputs are concatenated back.
//!
//! Why: on burn-flex only the large matmuls use both cores; norms, softmax, activations,
//! copies and the conv encoder's im2col run on one thread, so a paper-size CAMD forward of one
//! classifier-free-guidance pair keeps about 1.25 of 2 cores busy. Every clip's forward is
//! independent of the others (attention, norms and the DEFE global token are per clip), so
//! running the conditional and the unconditional half side by side keeps all cores busy for the
//! whole forward. The outputs are the same computation per clip; only the schedule changes.
//!
//! CAMD's frame tokens (`poseEmbedding` + DEFE) depend on `x_t` alone, and both halves of a
//! guidance pair carry the same `x_t`: [`camd_sharing_frames`] computes them once per distinct clip,
//! on all cores, before the per-clip chunks run the text-dependent rest (≈ 8 % of a pair's
//! forward in an A/B; docs/performance.md).
//!
//! Only inference tensors on the CPU backends are split: autodiff graphs (training) and GPU
//! backends (which parallelise inside each kernel) take the whole batch in one call.

use std::ops::Range;

use burn::tensor::{Bool, Int, Tensor, TensorData};
use rayon::prelude::*;

use crate::backend::is_cpu_inference;
use crate::camd::Camd;
use crate::denoiser::TextCondition;

/// The inputs of one `Denoiser::denoise` call.
#[derive(Clone, Debug)]
pub struct DenoiseInputs {
    /// `(B, N, F)` noised motion.
    pub x_t: Tensor<3>,
    /// `(B)` diffusion steps.
    pub timesteps: Tensor<1, Int>,
    /// Text condition of batch B.
    pub text: TextCondition,
    /// `(B)` condition dropped.
    pub drop_condition: Tensor<1, Bool>,
    /// Optional `(B, N)` valid frames.
    pub frame_mask: Option<Tensor<2, Bool>>,
}

impl DenoiseInputs {
    /// Clips `start..end` of every input.
    fn rows(&self, start: usize, end: usize) -> Self {
        let len = end - start;
        Self {
            x_t: self.x_t.clone().narrow(0, start, len),
            timesteps: self.timesteps.clone().narrow(0, start, len),
            text: self.text.rows(start..end),
            drop_condition: self.drop_condition.clone().narrow(0, start, len),
            frame_mask: self.frame_mask.clone().map(|m| m.narrow(0, start, len)),
        }
    }
}

/// Contiguous clip ranges, one per worker thread (at most one range per clip), or `None` when
/// the call should not be split: one clip, one thread, or not a CPU inference call.
///
/// # Shapes
/// - `x_t`: `(B, N, F)`
pub fn chunk_ranges(x_t: &Tensor<3>, threads: usize) -> Option<Vec<(usize, usize)>> {
    let batch = x_t.dims()[0];
    let chunks = threads.min(batch);
    if chunks < 2 || !is_cpu_inference(&x_t.device()) {
        return None;
    }
    let ranges = (0..chunks)
        .map(|c| (c * batch / chunks, (c + 1) * batch / chunks))
        .collect();
    Some(ranges)
}

/// Runs `denoise` on each chunk of `inputs` concurrently (rayon's pool) and concatenates the
/// outputs in clip order; `denoise` also gets the chunk's clip range.
///
/// # Shapes
/// - output: `(B, N, F)`, like `denoise` on the whole batch
pub fn denoise_in_chunks(
    inputs: &DenoiseInputs,
    ranges: &[(usize, usize)],
    denoise: impl Fn(DenoiseInputs, Range<usize>) -> Tensor<3> + Sync,
) -> Tensor<3> {
    let outputs: Vec<Tensor<3>> = ranges
        .par_iter()
        .map(|&(start, end)| denoise(inputs.rows(start, end), start..end))
        .collect();
    Tensor::cat(outputs, 0)
}

/// For every clip of `x`, the index of the first clip with the same values; `None` when no two
/// clips are equal (NaN never equals anything, so such clips count as distinct).
///
/// # Shapes
/// - `x`: `(B, N, F)`
pub fn first_equal_clips(x: &Tensor<3>) -> Option<Vec<usize>> {
    let batch = x.dims()[0];
    let values = x.clone().into_data().convert::<f32>();
    let values = values.as_slice::<f32>().ok()?;
    let len = values.len() / batch.max(1);
    let clip = |b: usize| &values[b * len..(b + 1) * len];
    let first: Vec<usize> = (0..batch)
        .map(|b| (0..b).find(|&a| clip(a) == clip(b)).unwrap_or(b))
        .collect();
    first
        .iter()
        .enumerate()
        .any(|(b, &a)| a != b)
        .then_some(first)
}

/// CAMD on chunks of `inputs` (as [`denoise_in_chunks`]) when some clips share `x_t`: their
/// frame tokens are computed once, the distinct clips' first (themselves split across the
/// workers when there are several), then each chunk's text-dependent rest. `None` when every
/// clip differs (nothing to share: the caller splits the whole forward).
///
/// # Shapes
/// - output: `(B, N, F)`, like `model.denoise` on the whole batch
pub fn camd_sharing_frames(
    model: &Camd,
    inputs: &DenoiseInputs,
    ranges: &[(usize, usize)],
) -> Option<Tensor<3>> {
    let frames_out = inputs.x_t.dims()[1];
    let first = first_equal_clips(&inputs.x_t)?;
    let distinct: Vec<usize> = (0..first.len()).filter(|&b| first[b] == b).collect();
    let device = inputs.x_t.device();
    let index = |ids: Vec<usize>| {
        let ids: Vec<i64> = ids.into_iter().map(|i| i as i64).collect();
        let len = ids.len();
        Tensor::<1, Int>::from_data(TensorData::new(ids, [len]), &device)
    };
    let x_distinct = inputs.x_t.clone().select(0, index(distinct.clone()));
    let tokens = match chunk_ranges(&x_distinct, rayon::current_num_threads()) {
        Some(parts) => {
            let chunks: Vec<Tensor<3>> = parts
                .par_iter()
                .map(|&(s, e)| model.frame_tokens(x_distinct.clone().narrow(0, s, e - s)))
                .collect();
            Tensor::cat(chunks, 0)
        }
        None => model.frame_tokens(x_distinct),
    };
    let slot = first
        .iter()
        .map(|a| distinct.iter().position(|d| d == a).unwrap_or(0));
    let frames = tokens.select(0, index(slot.collect()));
    Some(denoise_in_chunks(inputs, ranges, |c, clips| {
        let frames = frames.clone().narrow(0, clips.start, clips.len());
        model.denoise_frames(frames, frames_out, c.timesteps, &c.text, c.drop_condition)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Distribution, TensorData};

    #[test]
    fn ranges_cover_the_batch_once_in_order() {
        let device = crate::test_device();
        let x: Tensor<3> = Tensor::random([5, 2, 3], Distribution::Default, &device);
        match chunk_ranges(&x, 2) {
            Some(r) => assert_eq!(r, vec![(0, 2), (2, 5)]),
            None => assert!(!is_cpu_inference(&device)),
        }
        assert_eq!(chunk_ranges(&x, 1), None);
        let one: Tensor<3> = Tensor::random([1, 2, 3], Distribution::Default, &device);
        assert_eq!(chunk_ranges(&one, 8), None);
    }

    #[test]
    fn autodiff_tensors_are_not_split() {
        let device = crate::test_device().autodiff();
        let x: Tensor<3> = Tensor::random([4, 2, 3], Distribution::Default, &device);
        assert_eq!(chunk_ranges(&x, 4), None);
    }

    #[test]
    fn chunks_are_concatenated_in_clip_order() {
        let device = crate::test_device();
        let b = 4;
        let x: Tensor<3> = Tensor::from_data(
            TensorData::new((0..b * 2).map(|v| v as f32).collect::<Vec<_>>(), [b, 2, 1]),
            &device,
        );
        let inputs = DenoiseInputs {
            x_t: x.clone(),
            timesteps: Tensor::from_data(TensorData::new(vec![1i64, 2, 3, 4], [b]), &device),
            text: TextCondition {
                sentence: Tensor::zeros([b, 3], &device),
                words: Tensor::zeros([b, 2, 3], &device),
                word_mask: Tensor::from_data(TensorData::new(vec![true; b * 2], [b, 2]), &device),
            },
            drop_condition: Tensor::from_data(TensorData::new(vec![false; b], [b]), &device),
            frame_mask: None,
        };
        // A per-clip function of the inputs: x + t, broadcast over frames.
        let out = denoise_in_chunks(&inputs, &[(0, 1), (1, 3), (3, 4)], |c, _| {
            let t = c.timesteps.float().reshape([c.x_t.dims()[0], 1, 1]);
            c.x_t + t
        });
        let expected: Vec<f32> = (0..b * 2).map(|v| v as f32 + (v / 2 + 1) as f32).collect();
        assert_eq!(out.into_data().try_to_vec::<f32>().unwrap(), expected);
    }
}
