//! Splicing a regenerated motion into the motion it edits, in joint space: every kept (frame,
//! joint) is the original's exactly, and the rest is the regenerated motion moved by the
//! correction its kept neighbours needed.
//!
//! Why: an edit keeps entries of the *features*, and features are not the joints — they are on
//! the target skeleton (`uniform_skeleton` retargets every clip), in float32 and, for joints
//! input, one frame short. So even a perfectly inpainted edit (issue #40's root-path projection
//! included) recovers kept joints a few millimetres to centimetres from where they were: the
//! difference between the clip and its own features. A user who keeps frames 0–40 wants frames
//! 0–40, so the splice takes that difference `D = original − regenerated` at every kept entry
//! and carries it to the free ones: a free joint in a frame with kept joints takes the `D` of
//! the nearest kept joint along the skeleton (the body stays attached where a kept limb joins a
//! free one), and a frame with nothing kept takes, joint by joint, the linear blend of the `D`s
//! of the nearest frames before and after it that have (the regenerated stretch arrives where
//! the next kept part starts, without a jump).

use glam::DVec3;

use crate::skeleton::{JOINTS, PARENTS};

/// Which (frame, joint) entries an edit keeps.
#[derive(Clone, Debug, PartialEq)]
pub struct KeptJoints {
    frames: usize,
    kept: Vec<[bool; JOINTS]>,
}

impl KeptJoints {
    /// Nothing kept in `frames` frames.
    pub fn none(frames: usize) -> Self {
        Self {
            frames,
            kept: vec![[false; JOINTS]; frames],
        }
    }

    /// Also keeps every joint of frames `range` (clipped to the motion).
    pub fn keep_frames(mut self, range: std::ops::Range<usize>) -> Self {
        let end = range.end.min(self.frames);
        for f in self.kept[range.start.min(end)..end].iter_mut() {
            *f = [true; JOINTS];
        }
        self
    }

    /// Also keeps `joints` (22 flags) in every frame.
    pub fn keep_joints(mut self, joints: &[bool; JOINTS]) -> Self {
        for f in self.kept.iter_mut() {
            for (k, j) in f.iter_mut().zip(joints) {
                *k |= *j;
            }
        }
        self
    }

    /// Frames of the motion.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Whether joint `j` of frame `t` is kept.
    pub fn is_kept(&self, t: usize, j: usize) -> bool {
        self.kept[t][j]
    }
}

/// What [`splice`] had to correct.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpliceReport {
    /// Largest distance (m) between a kept original joint and the regenerated one.
    pub max_kept_correction_m: f64,
    /// Mean of that distance over the kept entries (m).
    pub mean_kept_correction_m: f64,
}

/// `regenerated` with every kept entry of `original` put back and the corrections carried to
/// the free entries (module docs). Both are (T, 22) joints of the same T.
///
/// # Shapes
/// `original`, `regenerated`: (T, 22) → (T, 22).
pub fn splice(
    original: &[[DVec3; JOINTS]],
    regenerated: &[[DVec3; JOINTS]],
    keep: &KeptJoints,
) -> (Vec<[DVec3; JOINTS]>, SpliceReport) {
    let frames = keep.frames.min(original.len()).min(regenerated.len());
    let mut report = SpliceReport::default();
    let mut kept_entries = 0usize;
    // Corrections of frames with any kept joint (None for frames with nothing kept).
    let mut corrections: Vec<Option<[DVec3; JOINTS]>> = vec![None; frames];
    for (t, slot) in corrections.iter_mut().enumerate() {
        let kept = &keep.kept[t];
        if !kept.iter().any(|&k| k) {
            continue;
        }
        let mut d = [DVec3::ZERO; JOINTS];
        for j in (0..JOINTS).filter(|&j| kept[j]) {
            d[j] = original[t][j] - regenerated[t][j];
            report.max_kept_correction_m = report.max_kept_correction_m.max(d[j].length());
            report.mean_kept_correction_m += d[j].length();
            kept_entries += 1;
        }
        for j in (0..JOINTS).filter(|&j| !kept[j]) {
            d[j] = d[nearest_kept(kept, j)];
        }
        *slot = Some(d);
    }
    if kept_entries > 0 {
        report.mean_kept_correction_m /= kept_entries as f64;
    }
    let out = (0..frames)
        .map(|t| {
            let d = corrections[t].unwrap_or_else(|| blended(&corrections, t));
            std::array::from_fn(|j| {
                if keep.kept[t][j] {
                    original[t][j]
                } else {
                    regenerated[t][j] + d[j]
                }
            })
        })
        .collect();
    (out, report)
}

/// The kept joint closest to `j` along the skeleton (fewest bones between them).
fn nearest_kept(kept: &[bool; JOINTS], j: usize) -> usize {
    let mut seen = [false; JOINTS];
    let mut queue = std::collections::VecDeque::from([j]);
    seen[j] = true;
    while let Some(n) = queue.pop_front() {
        if kept[n] {
            return n;
        }
        let parent = usize::try_from(PARENTS[n]).ok();
        let children = (0..JOINTS).filter(|&c| PARENTS[c] == n as i32);
        for m in parent.into_iter().chain(children) {
            if !seen[m] {
                seen[m] = true;
                queue.push_back(m);
            }
        }
    }
    j
}

/// Linear blend of the corrections of the nearest frames before and after `t` that have one
/// (the one there is at either end).
fn blended(corrections: &[Option<[DVec3; JOINTS]>], t: usize) -> [DVec3; JOINTS] {
    let before = (0..t).rev().find_map(|i| corrections[i].map(|d| (i, d)));
    let after = (t + 1..corrections.len()).find_map(|i| corrections[i].map(|d| (i, d)));
    match (before, after) {
        (Some((a, da)), Some((b, db))) => {
            let w = (t - a) as f64 / (b - a) as f64;
            std::array::from_fn(|j| da[j].lerp(db[j], w))
        }
        (Some((_, d)), None) | (None, Some((_, d))) => d,
        (None, None) => [DVec3::ZERO; JOINTS],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::joint;

    fn motion(frames: usize, shift: f64) -> Vec<[DVec3; JOINTS]> {
        (0..frames)
            .map(|t| std::array::from_fn(|j| DVec3::new(j as f64, 1.0, t as f64 + shift)))
            .collect()
    }

    #[test]
    fn kept_frames_are_the_original_and_gaps_blend() {
        let (original, regenerated) = (motion(10, 0.0), motion(10, 0.5));
        let keep = KeptJoints::none(10).keep_frames(0..3).keep_frames(8..10);
        let (out, report) = splice(&original, &regenerated, &keep);
        assert_eq!(out[..3], original[..3]);
        assert_eq!(out[8..], original[8..]);
        // Both ends needed −0.5: the gap gets −0.5 too, so it lands on the original.
        assert!((out[5][4] - original[5][4]).length() < 1e-12);
        assert!((report.max_kept_correction_m - 0.5).abs() < 1e-12);
    }

    #[test]
    fn free_joints_follow_the_nearest_kept_joint() {
        let original = motion(4, 0.0);
        let mut regenerated = motion(4, 0.0);
        for f in regenerated.iter_mut() {
            f[joint::PELVIS].x += 0.1;
        }
        let mut legs = [false; JOINTS];
        legs[joint::PELVIS] = true;
        let (out, _) = splice(
            &original,
            &regenerated,
            &KeptJoints::none(4).keep_joints(&legs),
        );
        assert_eq!(out[2][joint::PELVIS], original[2][joint::PELVIS]);
        // The spine hangs from the pelvis: it moves with the pelvis' correction (−0.1 in x).
        assert!((out[2][joint::SPINE1].x - (original[2][joint::SPINE1].x - 0.1)).abs() < 1e-12);
    }
}
