//! Long motions from a sequence of captions with DoubleTake (PriorMDM, Shafir et al. 2023), as
//! SemanticBoost's demo runs it: `mdm/double_take.py`, called from `mdm/sample.py` with
//! `handshake_size = 20` and `blend_size = 10` ([`DoubleTake::default`]). One caption makes one
//! segment of at most the model's window; the result is one continuous motion of any length.
//!
//! **First take** (`double_take_arb_len`'s first `p_sample_loop(unfolding_handshake=h)`): the
//! n segments are sampled as ONE guided batch, each row padded to the window with a frame mask.
//! After every denoising step the last h frames of segment i−1 and the first h frames of
//! segment i (the *handshake*) are replaced in x_t by their cross-fade `suffix·(1−α) + prefix·α`,
//! α = k/h for handshake frame k, so neighbours agree on their shared frames at every step.
//! Unfolding (`unfold_sample_arb_len`) keeps segment 0 whole and appends segment i from frame h
//! on: the output has Σ lengths − (n−1)·h frames and segment i ends at the reference's
//! `step_sizes[i]`.
//!
//! **Second take** (the second `p_sample_loop`): the seams are refined unconditionally
//! (`uncond = 1`, guidance 0) by inpainting: the motion around each handshake is imposed on x̂0
//! with weight 1 except the `blend` frames on each side of the handshake, whose weights ramp
//! from 0.85 (far side) to 0 (next to the handshake) as `torch.arange(0.85, 0, -0.85/b)`;
//! the run starts from the first take noised to the last step (`init_image` → `q_sample`). The
//! handshake and both blends are then copied back. Skipped when `blend < 2` (the reference's
//! ramps need two frames) or with one segment.
//!
//! **Deviation 1**: the reference keeps the handshake itself at weight 1 in the second take;
//! we re-generate it with the blends (weight [`HANDSHAKE_WEIGHT`] = 0), see that constant.
//!
//! **Deviation 2**: the reference gives each seam's second take the interiors of both
//! neighbours (`len_i + len_{i+1} − 3h` frames), longer than our models' window. Every frame
//! outside the blends is imposed with weight 1 anyway, so we crop that context to
//! [`DoubleTake::context`] frames on each side of the blends (h by default: 80 frames per
//! seam with the defaults) and sample a tensor only that long (frame-masked like any padded
//! batch); it changes what the model sees around the seam, not which frames are kept, and
//! makes the second take cost a fraction of the first.
//!
//! **Deviation 3**: the second take keeps the first take's root (its [`ROOT_CHANNELS`], weight 1
//! on every frame) and re-generates the pose only. The first take's handshake already
//! cross-fades two guided roots smoothly; left free, the unconditional second take of the
//! everyday model (which has seen many seated and crouched clips) sank the pelvis 0.4 m into a
//! crouch inside the handshake of "turns left" → "walks backward", a 17 cm drop in one frame.
//!
//! **Deviation 4**: a seam keeps its second take only when that does not make it rougher than
//! the first take (`SeamGuard`): no joint's root-relative position may move between two frames
//! of the refined span (and the frames joining it) by more than [`SEAM_GUARD_RATIO`] × the
//! larger of the first take's own worst step there and its 99th-percentile step over the whole
//! motion. The first take's handshake is a cross-fade of two guided samples, smooth by
//! construction; the unconditional second take is the weakest branch of a small model (trained
//! on 10 % dropped captions) and, on a fine-tuned everyday model, swung a wrist 0.36 m in one
//! frame inside a handshake. [`LongMotion::second_take_kept`] says which seams kept it.
//!
//! Segments shorter than the reference's `min_arb_len = 2h + 2b + 10` are an error here (the
//! reference silently lengthens them).

use std::ops::{ControlFlow, Range};

use burn::tensor::{Device, Tensor, TensorData};
use semboost_model::{Denoiser, TextCondition};
use semboost_motion::skeleton::FPS;
use serde::Serialize;

use crate::error::{DiffusionError, Result};
use crate::gaussian::q_sample;
use crate::guidance::{text_rows, GuidedDenoiser};
use crate::host::{frame_mask, read_back};
use crate::inpaint::Inpainting;
use crate::noise::SeededRng;
use crate::pipeline::GeneratedMotion;
use crate::sampler::{SampleProgress, Sampler};

/// `handshake_size` of SemanticBoost's `mdm/sample.py`.
pub const DEFAULT_HANDSHAKE: usize = 20;
/// `blend_size` of SemanticBoost's `mdm/sample.py`.
pub const DEFAULT_BLEND: usize = 10;
/// Most captions in one long motion: the first take samples them all in one batch.
pub const MAX_SEGMENTS: usize = 64;
/// Longest long motion: 10 minutes at 20 fps.
pub const MAX_TOTAL_FRAMES: usize = semboost_motion::limits::MAX_GENERATED_FRAMES;
/// The `+ 10` of the reference's `min_arb_len = 2h + 2b + 10`: frames of a segment that belong
/// to no handshake and no blend.
const MIN_OWN_FRAMES: usize = 10;
/// The reference's inpainting weight at the far end of a blend.
const BLEND_PEAK: f32 = 0.85;
/// Second-take weight of the handshake frames. The reference keeps them (1), next to blend
/// frames of weight ≈ 0: on the demo model that step in the mask left a velocity hitch at the
/// handshake's edges (root 5.4 → 0.5 cm/frame from one frame to the next) which the first take
/// did not have. Re-generating the handshake with the blends (0) makes the weights fall
/// continuously from the kept motion into the transition.
const HANDSHAKE_WEIGHT: f32 = 0.0;

/// How much rougher than the first take a seam's second take may be (deviation 4): the ratio
/// of the seam tests (`tests/long_motion.rs`: 1.5 × the 99th percentile inside the segments).
pub const SEAM_GUARD_RATIO: f32 = 1.5;

/// The root-relative joint positions (`ric_data`), the same channels in the 263 and 269
/// layouts: what the seam guard measures.
const POSE_CHANNELS: Range<usize> = semboost_motion::features::layout_263::RIC;

/// The root's features (rotation velocity, xz velocity, height): the first four of both the 263
/// and the 269 layout. The second take keeps them from the first (deviation 3).
const ROOT_CHANNELS: Range<usize> = 0..semboost_motion::features::layout_263::ROOT_Y.end;

/// DoubleTake's two parameters (frames at 20 fps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct DoubleTake {
    /// Frames neighbouring segments share (first take).
    pub handshake: usize,
    /// Frames re-generated on each side of a handshake (second take).
    pub blend: usize,
}

impl Default for DoubleTake {
    fn default() -> Self {
        Self {
            handshake: DEFAULT_HANDSHAKE,
            blend: DEFAULT_BLEND,
        }
    }
}

impl DoubleTake {
    /// Shortest segment: the reference's `min_arb_len = 2h + 2b + 10`.
    pub fn min_segment(&self) -> usize {
        2 * self.handshake + 2 * self.blend + MIN_OWN_FRAMES
    }

    /// Imposed frames the second take shows on each side of the blends (within `window`).
    pub fn context(&self, window: usize) -> usize {
        let room = window.saturating_sub(self.handshake + 2 * self.blend) / 2;
        self.handshake.min(room)
    }

    fn has_second_take(&self, segments: usize) -> bool {
        segments > 1 && self.blend >= 2
    }
}

/// A validated long-motion layout: segment lengths (each with its handshakes) in a window.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct LongPlan {
    /// Frames of each segment, handshakes included.
    pub lengths: Vec<usize>,
    /// Handshake and blend.
    pub double_take: DoubleTake,
    /// The model's window (longest segment).
    pub window: usize,
}

impl LongPlan {
    /// Checks every limit before any work: 1..=[`MAX_SEGMENTS`] segments, each of
    /// [`DoubleTake::min_segment`]..=`window` frames (any positive length for one segment),
    /// at most [`MAX_TOTAL_FRAMES`] in all.
    pub fn new(lengths: &[usize], double_take: DoubleTake, window: usize) -> Result<Self> {
        let n = lengths.len();
        if n == 0 || n > MAX_SEGMENTS {
            return Err(DiffusionError::input(format!(
                "a long motion needs 1..={MAX_SEGMENTS} segments, got {n}"
            )));
        }
        if n > 1 && double_take.handshake == 0 {
            return Err(DiffusionError::input(
                "the handshake must be at least 1 frame",
            ));
        }
        let min = if n > 1 { double_take.min_segment() } else { 1 };
        if min > window {
            return Err(DiffusionError::input(format!(
                "handshake {} and blend {} need segments of {min} frames (2·handshake + 2·blend + {MIN_OWN_FRAMES}), longer than the model's window of {window}",
                double_take.handshake, double_take.blend
            )));
        }
        for (i, &len) in lengths.iter().enumerate() {
            if len < min || len > window {
                return Err(DiffusionError::input(format!(
                    "segment {} has {len} frames ({:.2} s); each must have {min}..={window} frames ({:.2}..={:.2} s: at least 2·handshake + 2·blend + {MIN_OWN_FRAMES}, at most the model's window)",
                    i + 1,
                    len as f64 / FPS as f64,
                    min as f64 / FPS as f64,
                    window as f64 / FPS as f64
                )));
            }
        }
        let plan = Self {
            lengths: lengths.to_vec(),
            double_take,
            window,
        };
        if plan.total_frames() > MAX_TOTAL_FRAMES {
            return Err(DiffusionError::input(format!(
                "the long motion would have {} frames, over the limit of {MAX_TOTAL_FRAMES} ({} s)",
                plan.total_frames(),
                MAX_TOTAL_FRAMES as f32 / FPS
            )));
        }
        Ok(plan)
    }

    /// Frames of the whole motion: Σ lengths − (n − 1)·handshake.
    pub fn total_frames(&self) -> usize {
        self.ends().last().copied().unwrap_or(0)
    }

    /// The reference's `step_sizes`: where each segment ends in the output (exclusive).
    pub fn ends(&self) -> Vec<usize> {
        let h = self.double_take.handshake;
        let mut end = 0;
        self.lengths
            .iter()
            .enumerate()
            .map(|(i, &len)| {
                end += if i == 0 { len } else { len - h };
                end
            })
            .collect()
    }

    /// Output frames of each segment, handshakes included (neighbours overlap by h).
    pub fn segments(&self) -> Vec<Range<usize>> {
        self.ends()
            .iter()
            .zip(&self.lengths)
            .map(|(&end, &len)| end - len..end)
            .collect()
    }

    /// Output frames each pair of neighbours shares (the handshakes).
    pub fn seams(&self) -> Vec<Range<usize>> {
        let h = self.double_take.handshake;
        let ends = self.ends();
        ends[..ends.len() - 1].iter().map(|&e| e - h..e).collect()
    }

    /// Output frames the second take shows for seam `k`: the reference's context (both
    /// neighbours without their outer handshakes) cut to [`DoubleTake::context`] around the
    /// blends.
    fn second_take_crop(&self, k: usize) -> Range<usize> {
        let DoubleTake {
            handshake: h,
            blend: b,
        } = self.double_take;
        let segments = self.segments();
        let seam = &self.seams()[k];
        let context = self.double_take.context(self.window);
        let start = (segments[k].start + h).max(seam.start - b - context);
        let end = (segments[k + 1].end - h).min(seam.end + b + context);
        start..end
    }
}

/// One caption's place in a long motion.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct SegmentSpan {
    /// The caption.
    pub text: String,
    /// First output frame (inclusive), handshake with the previous segment included.
    pub start: usize,
    /// Last output frame (exclusive), handshake with the next segment included.
    pub end: usize,
}

/// A generated long motion and where its captions are.
#[derive(Clone, Debug)]
pub struct LongMotion {
    /// The whole motion; `text` joins the captions with " | ".
    pub motion: GeneratedMotion,
    /// Each caption's frames.
    pub segments: Vec<SegmentSpan>,
    /// The handshakes (output frames shared by neighbours).
    pub seams: Vec<Range<usize>>,
    /// The parameters used.
    pub double_take: DoubleTake,
    /// Per seam: whether its second take was kept (deviation 4); empty without a second take.
    pub second_take_kept: Vec<bool>,
}

/// [`double_take_sample`]'s result.
#[derive(Clone, Debug)]
pub struct DoubleTakeRows {
    /// The whole motion's normalised features, row-major.
    pub rows: Vec<f32>,
    /// Per seam: whether its second take was kept; empty without a second take.
    pub second_take_kept: Vec<bool>,
}

/// DoubleTake on any denoiser: `text` holds one caption per segment of `plan`; returns the
/// normalised features of the whole motion and which seams kept their second take.
///
/// # Shapes
/// - `text`: batch n = `plan.lengths.len()`; output `plan.total_frames() · F` values
pub fn double_take_sample<M: Denoiser + ?Sized>(
    model: &M,
    sampler: &Sampler,
    text: &TextCondition,
    plan: &LongPlan,
    progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
) -> Result<DoubleTakeRows> {
    let n = plan.lengths.len();
    if text.sentence.dims()[0] != n || plan.window > model.max_frames() {
        return Err(DiffusionError::shape(
            "double take text",
            format!("{n} captions, window ≤ {}", model.max_frames()),
            &[text.sentence.dims()[0], plan.window],
        ));
    }
    let takes = 1 + usize::from(plan.double_take.has_second_take(n));
    let mut rng = SeededRng::new(sampler.config().seed);
    let first = first_take(model, sampler, text, plan, &mut rng, &mut |p| {
        progress(overall(p, 0, takes))
    })?;
    let long = unfold(&read_back(first)?, plan, model.feature_dim());
    if takes == 1 {
        return Ok(DoubleTakeRows {
            rows: long,
            second_take_kept: Vec::new(),
        });
    }
    second_take(model, sampler, text, plan, long, &mut rng, &mut |p| {
        progress(overall(p, 1, takes))
    })
}

/// Progress of take `take` of `takes` as steps of the whole run.
fn overall(p: SampleProgress, take: usize, takes: usize) -> SampleProgress {
    SampleProgress {
        done: take * p.total + p.done,
        total: takes * p.total,
        timestep: p.timestep,
    }
}

fn first_take<M: Denoiser + ?Sized>(
    model: &M,
    sampler: &Sampler,
    text: &TextCondition,
    plan: &LongPlan,
    rng: &mut SeededRng,
    progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
) -> Result<Tensor<3>> {
    let (n, window, dim) = (plan.lengths.len(), plan.window, model.feature_dim());
    let device = text.sentence.device();
    let mask = frame_mask(&plan.lengths, window, &device);
    let guided = GuidedDenoiser::new(model, text, sampler.config().guidance_scale, Some(mask))?;
    let x_end = rng.normal([n, window, dim], &device);
    if n == 1 {
        return sampler.sample_loop(&guided, x_end, rng, None, &mut |x| x, progress);
    }
    let alpha = handshake_alpha(plan.double_take.handshake, dim, &device);
    let mut blend = |x: Tensor<3>| handshake_blend(x, &plan.lengths, &alpha);
    sampler.sample_loop(&guided, x_end, rng, None, &mut blend, progress)
}

/// α = k/h for handshake frame k, as a `(1, h, F)` tensor.
fn handshake_alpha(h: usize, dim: usize, device: &Device) -> Tensor<3> {
    let values: Vec<f32> = (0..h)
        .flat_map(|k| std::iter::repeat_n(k as f32 / h as f32, dim))
        .collect();
    Tensor::from_data(TensorData::new(values, [1, h, dim]), device)
}

/// The reference's unfolding blend: both copies of every handshake become
/// `suffix·(1−α) + prefix·α`.
///
/// # Shapes
/// - `x`: `(n, window, F)`; `alpha`: `(1, h, F)`; output `(n, window, F)`
fn handshake_blend(x: Tensor<3>, lengths: &[usize], alpha: &Tensor<3>) -> Tensor<3> {
    let [_, h, dim] = alpha.dims();
    let mut x = x;
    for i in 1..lengths.len() {
        let len = lengths[i - 1];
        let suffix = x.clone().slice([i - 1..i, len - h..len, 0..dim]);
        let prefix = x.clone().slice([i..i + 1, 0..h, 0..dim]);
        let blend =
            suffix * (alpha.clone().mul_scalar(-1.0).add_scalar(1.0)) + prefix * alpha.clone();
        x = x.slice_assign([i - 1..i, len - h..len, 0..dim], blend.clone());
        x = x.slice_assign([i..i + 1, 0..h, 0..dim], blend);
    }
    x
}

/// `unfold_sample_arb_len`: segment 0 whole, then segment i from frame h on.
fn unfold(rows: &[f32], plan: &LongPlan, dim: usize) -> Vec<f32> {
    let (window, h) = (plan.window, plan.double_take.handshake);
    let mut out = Vec::with_capacity(plan.total_frames() * dim);
    for (i, &len) in plan.lengths.iter().enumerate() {
        let skip = if i == 0 { 0 } else { h };
        let base = i * window * dim;
        out.extend_from_slice(&rows[base + skip * dim..base + len * dim]);
    }
    out
}

/// Inpainting weights of seam `k`'s crop: 1, with the blends ramping down to the handshake.
fn seam_weights(plan: &LongPlan, k: usize) -> Vec<f32> {
    let crop = plan.second_take_crop(k);
    let seam = &plan.seams()[k];
    let b = plan.double_take.blend;
    crop.map(|t| {
        if (seam.start - b..seam.start).contains(&t) {
            let j = t - (seam.start - b);
            BLEND_PEAK * (1.0 - j as f32 / b as f32)
        } else if (seam.end..seam.end + b).contains(&t) {
            BLEND_PEAK * (t - seam.end) as f32 / b as f32
        } else if seam.contains(&t) {
            HANDSHAKE_WEIGHT
        } else {
            1.0
        }
    })
    .collect()
}

fn second_take<M: Denoiser + ?Sized>(
    model: &M,
    sampler: &Sampler,
    text: &TextCondition,
    plan: &LongPlan,
    mut long: Vec<f32>,
    rng: &mut SeededRng,
    progress: &mut dyn FnMut(SampleProgress) -> ControlFlow<()>,
) -> Result<DoubleTakeRows> {
    let (seams, dim) = (plan.seams().len(), model.feature_dim());
    let crops: Vec<Range<usize>> = (0..seams).map(|k| plan.second_take_crop(k)).collect();
    let lengths: Vec<usize> = crops.iter().map(|c| c.len()).collect();
    // Only as wide as the longest crop: the seams cost a fraction of a full-window sample.
    let window = lengths.iter().copied().max().unwrap_or(1);
    let device = text.sentence.device();
    let mut known = vec![0.0f32; seams * window * dim];
    let mut weights = vec![0.0f32; seams * window * dim];
    for (k, crop) in crops.iter().enumerate() {
        let base = k * window * dim;
        known[base..base + crop.len() * dim]
            .copy_from_slice(&long[crop.start * dim..crop.end * dim]);
        for (t, w) in seam_weights(plan, k).into_iter().enumerate() {
            let frame = &mut weights[base + t * dim..base + (t + 1) * dim];
            frame.fill(w);
            frame[ROOT_CHANNELS].fill(1.0);
        }
    }
    let shape = [seams, window, dim];
    let inpaint = Inpainting::from_host(known.clone(), weights, shape, &device)?;
    let mask = frame_mask(&lengths, window, &device);
    let guided = GuidedDenoiser::unconditional(model, &text_rows(text, 0..seams), Some(mask))?;
    // `init_image`: the first take noised to the first step of the (respaced) reverse process.
    let last = sampler.num_steps() - 1;
    let known = Tensor::from_data(TensorData::new(known, shape), &device);
    let noise = rng.normal(shape, &device);
    let x_end = q_sample(
        &sampler.schedule().schedule,
        known,
        &vec![last; seams],
        noise,
    );
    let out = read_back(sampler.sample_loop(
        &guided,
        x_end,
        rng,
        Some(&inpaint),
        &mut |x| x,
        progress,
    )?)?;
    let b = plan.double_take.blend;
    let guard = SeamGuard::new(&long, dim);
    let mut second_take_kept = Vec::with_capacity(seams);
    for (k, (seam, crop)) in plan.seams().iter().zip(&crops).enumerate() {
        let refined = seam.start - b..seam.end + b;
        let local = (refined.start - crop.start) * dim + k * window * dim;
        let take = &out[local..local + refined.len() * dim];
        let keep = guard.accepts(&long, take, refined.clone());
        if keep {
            long[refined.start * dim..refined.end * dim].copy_from_slice(take);
        }
        second_take_kept.push(keep);
    }
    Ok(DoubleTakeRows {
        rows: long,
        second_take_kept,
    })
}

/// Deviation 4: whether a seam's second take is no rougher than the first take.
struct SeamGuard {
    dim: usize,
    /// The first take's 99th-percentile pose step over the whole motion; `None` for features
    /// without the pose channels, where there is nothing to measure.
    typical: Option<f32>,
}

impl SeamGuard {
    fn new(first: &[f32], dim: usize) -> Self {
        let typical = (dim >= POSE_CHANNELS.end).then(|| {
            let mut steps: Vec<f32> = (1..first.len() / dim)
                .flat_map(|t| pose_steps(first, dim, t))
                .collect();
            if steps.is_empty() {
                return 0.0;
            }
            let i = ((steps.len() - 1) as f32 * 0.99).round() as usize;
            *steps.select_nth_unstable_by(i, f32::total_cmp).1
        });
        Self { dim, typical }
    }

    /// Whether `take` (the rows of `span`) may replace those rows of `first`: its worst pose
    /// step over the span and the frames joining it stays within [`SEAM_GUARD_RATIO`] × the
    /// larger of `typical` and the first take's worst step there. Features without the pose
    /// channels always pass.
    fn accepts(&self, first: &[f32], take: &[f32], span: Range<usize>) -> bool {
        let (dim, Some(typical)) = (self.dim, self.typical) else {
            return true;
        };
        let joins = span.start.saturating_sub(1)..(span.end + 1).min(first.len() / dim);
        let local = &first[joins.start * dim..joins.end * dim];
        let mut candidate = local.to_vec();
        let offset = (span.start - joins.start) * dim;
        candidate[offset..offset + take.len()].copy_from_slice(take);
        let worst = |rows: &[f32]| {
            (1..rows.len() / dim)
                .flat_map(|t| pose_steps(rows, dim, t))
                .fold(0.0f32, f32::max)
        };
        worst(&candidate) <= SEAM_GUARD_RATIO * typical.max(worst(local))
    }
}

/// How far each joint's root-relative position (normalised) moves from frame t − 1 to t.
fn pose_steps(rows: &[f32], dim: usize, t: usize) -> impl Iterator<Item = f32> + '_ {
    let (before, now) = (&rows[(t - 1) * dim..t * dim], &rows[t * dim..(t + 1) * dim]);
    POSE_CHANNELS.step_by(3).map(move |c| {
        (c..c + 3)
            .map(|i| (now[i] - before[i]).powi(2))
            .sum::<f32>()
            .sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(lengths: &[usize]) -> LongPlan {
        LongPlan::new(lengths, DoubleTake::default(), 120).unwrap()
    }

    #[test]
    fn layout_follows_the_reference_step_sizes() {
        let p = plan(&[120, 100, 120]);
        assert_eq!(p.ends(), vec![120, 200, 300]);
        assert_eq!(p.total_frames(), 300);
        assert_eq!(p.segments(), vec![0..120, 100..200, 180..300]);
        assert_eq!(p.seams(), vec![100..120, 180..200]);
        // Context 20 each side of the 10-frame blends around the 20-frame handshake.
        assert_eq!(p.second_take_crop(0), 70..150);
        assert_eq!(p.second_take_crop(1), 150..230);
        let w = seam_weights(&p, 0);
        assert_eq!(w.len(), 80);
        assert_eq!(w[20], BLEND_PEAK); // first blend frame, far from the handshake
        assert!(w[29] < 0.1 && w[30] == HANDSHAKE_WEIGHT && w[49] == HANDSHAKE_WEIGHT);
        assert!(w[19] == 1.0 && w[50] == 0.0);
        assert!((w[59] - 0.765).abs() < 1e-6 && w[60] == 1.0);
    }

    #[test]
    fn handshake_blend_cross_fades_from_the_earlier_segment_into_the_later() {
        let device = semboost_model::test_device();
        let (h, dim, window) = (4usize, 2usize, 6usize);
        let lengths = [5, 6];
        // Segment 0 is all 1, segment 1 all 3 (its row padded to the window like the batch).
        let values: Vec<f32> = (0..2 * window * dim)
            .map(|i| if i < window * dim { 1.0 } else { 3.0 })
            .collect();
        let x = Tensor::<3>::from_data(TensorData::new(values, [2, window, dim]), &device);
        let out = handshake_blend(x, &lengths, &handshake_alpha(h, dim, &device));
        let out: Vec<f32> = out.into_data().try_to_vec::<f32>().unwrap();
        let at = |seg: usize, frame: usize| out[(seg * window + frame) * dim];
        for k in 0..h {
            // Handshake frame k: suffix·(1 − k/h) + prefix·k/h = 1 + 2k/h, in both copies.
            let want = 1.0 + 2.0 * k as f32 / h as f32;
            assert!(
                (at(0, lengths[0] - h + k) - want).abs() < 1e-6,
                "segment 0, handshake frame {k}"
            );
            assert!(
                (at(1, k) - want).abs() < 1e-6,
                "segment 1, handshake frame {k}"
            );
        }
        // Frames outside the handshake are untouched.
        assert_eq!(
            (at(0, 0), at(0, 5), at(1, 4), at(1, 5)),
            (1.0, 1.0, 3.0, 3.0)
        );
    }

    #[test]
    fn unfold_keeps_segment_zero_and_skips_later_handshakes() {
        let p = LongPlan::new(
            &[3, 4],
            DoubleTake {
                handshake: 1,
                blend: 0,
            },
            4,
        );
        assert!(p.is_err(), "3 < min 2+0+10");
        let p = LongPlan {
            lengths: vec![3, 4],
            double_take: DoubleTake {
                handshake: 1,
                blend: 0,
            },
            window: 4,
        };
        let rows: Vec<f32> = (0..8).map(|v| v as f32).collect();
        assert_eq!(unfold(&rows, &p, 1), vec![0.0, 1.0, 2.0, 5.0, 6.0, 7.0]);
    }

    /// `frames` rows of 263 features whose pose channels all follow `pose(t)`.
    fn rows_with_pose(frames: usize, pose: impl Fn(usize) -> f32) -> Vec<f32> {
        (0..frames)
            .flat_map(|t| {
                let mut row = vec![0.0f32; 263];
                row[POSE_CHANNELS].fill(pose(t));
                row
            })
            .collect()
    }

    #[test]
    fn seam_guard_keeps_a_smooth_second_take_and_refuses_a_jump() {
        let dim = 263;
        // The first take: every joint drifts 0.01 (normalised) per frame.
        let first = rows_with_pose(40, |t| 0.01 * t as f32);
        let guard = SeamGuard::new(&first, dim);
        let span = 10..30;
        let take = |pose: &dyn Fn(usize) -> f32| -> Vec<f32> {
            rows_with_pose(40, pose)[span.start * dim..span.end * dim].to_vec()
        };
        // A second take that bends away and back (steps ≤ 1.32×) and joins the kept frames.
        let bend = |t: usize| 0.02 * (std::f32::consts::PI * (t as f32 - 10.0) / 20.0).sin();
        let smooth = take(&|t| 0.01 * t as f32 + bend(t));
        assert!(guard.accepts(&first, &smooth, span.clone()));
        // One frame whose joints move 0.5 in a step (a wrist swung across in 1/20 s).
        let jump = take(&|t| 0.01 * t as f32 + if t == 20 { 0.5 } else { 0.0 });
        assert!(!guard.accepts(&first, &jump, span.clone()));
        // The junction counts too: a take that starts away from the kept frame 9.
        let offset = take(&|t| 0.01 * t as f32 + 0.2);
        assert!(!guard.accepts(&first, &offset, span.clone()));
        // Without the pose channels there is nothing to measure: the take is kept.
        let narrow = SeamGuard::new(&vec![0.0; 40 * 8], 8);
        assert!(narrow.accepts(&vec![0.0; 40 * 8], &vec![9.0; 20 * 8], span));
    }

    #[test]
    fn bad_layouts_are_refused() {
        let dt = DoubleTake::default();
        semboost_motion::assert_err!(LongPlan::new(&[], dt, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("a long motion needs 1..=64 segments, got 0"));
        semboost_motion::assert_err!(LongPlan::new(&[120, 0], dt, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("segment 2 has 0 frames (0.00 s); each must have "));
        semboost_motion::assert_err!(LongPlan::new(&[120, 69], dt, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("segment 2 has 69 frames (3.45 s); each must have"));
        semboost_motion::assert_err!(LongPlan::new(&[120, 121], dt, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("segment 2 has 121 frames (6.05 s); each must hav"));
        assert!(LongPlan::new(&[50], dt, 120).is_ok());
        semboost_motion::assert_err!(LongPlan::new(&vec![120; 65], dt, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("a long motion needs 1..=64 segments, got 65"));
        assert!(
            LongPlan::new(&vec![250; 63], dt, 250).is_err(),
            "over 12000 frames"
        );
        let wide = DoubleTake {
            handshake: 50,
            blend: 10,
        };
        semboost_motion::assert_err!(LongPlan::new(&[120, 120], wide, 120), Err(crate::DiffusionError::InvalidInput(m)) if m.contains("handshake 50 and blend 10 need segments of 130 f"));
    }
}
