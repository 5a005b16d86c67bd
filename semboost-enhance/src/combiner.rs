//! The combiner (paper §3.1): per-frame statuses → a short sequence of distinct statuses with
//! its repetitions found, ready to be put into words.
//!
//! 1. [`remove_flicker`]: runs shorter than `min_run` frames are absorbed by their longer
//!    neighbour (a status held for a few frames is a classifier wobble at a threshold);
//! 2. [`downsample`]: one status per `step` frames, the majority of its window;
//! 3. [`merge_duplicates`]: consecutive equal statuses become one;
//! 4. [`segments`]: alternations that repeat ("left front, left back, left front, left back")
//!    become one [`Segment::Repeated`] — rendered "… repeatly";
//! 5. [`join_segments`]: "A", "A, then B", "A, then B, finally C".

/// Shortest cycle (in items) a repetition may have; 2 = back-and-forth.
pub const MIN_CYCLE: usize = 2;
/// Longest cycle (in items) a repetition may have: longer patterns read better listed.
pub const MAX_CYCLE: usize = 3;
/// A cycle must be seen this many times in full to be called repeated: once is a sequence,
/// twice is a pattern.
pub const MIN_CYCLE_REPEATS: usize = 2;

/// Replaces runs shorter than `min_run` frames by the status of their longer neighbour (the
/// earlier one on a tie), until every run is at least `min_run` long or the clip is one run.
pub fn remove_flicker<S: Copy + PartialEq>(statuses: &mut [S], min_run: usize) {
    if min_run <= 1 {
        return;
    }
    loop {
        let runs = runs(statuses);
        if runs.len() <= 1 {
            return;
        }
        // The shortest offending run first, the earliest on a tie: deterministic and stable.
        let Some((i, _)) = runs
            .iter()
            .enumerate()
            .filter(|(_, r)| r.1 < min_run)
            .min_by_key(|(i, r)| (r.1, *i))
        else {
            return;
        };
        let (start, len) = runs[i];
        let before = i.checked_sub(1).map(|k| runs[k]);
        let after = runs.get(i + 1).copied();
        let fill = match (before, after) {
            (Some(b), Some(a)) if a.1 > b.1 => statuses[a.0],
            (Some(b), _) => statuses[b.0],
            (None, Some(a)) => statuses[a.0],
            (None, None) => return,
        };
        statuses[start..start + len]
            .iter_mut()
            .for_each(|s| *s = fill);
    }
}

/// `(start, length)` of every run of equal statuses.
fn runs<S: PartialEq>(statuses: &[S]) -> Vec<(usize, usize)> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (t, s) in statuses.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if statuses[run.0] == *s => run.1 += 1,
            _ => runs.push((t, 1)),
        }
    }
    runs
}

/// One status per `step` frames: the most frequent status of each window (the earliest to
/// appear on a tie). `len / step` windows; the last one also takes the remainder. Empty when
/// the clip is shorter than one step or `step` is 0.
pub fn downsample<S: Copy + PartialEq>(statuses: &[S], step: usize) -> Vec<S> {
    if step == 0 {
        return Vec::new();
    }
    let windows = statuses.len() / step;
    (0..windows)
        .map(|w| {
            let end = if w + 1 == windows {
                statuses.len()
            } else {
                (w + 1) * step
            };
            majority(&statuses[w * step..end])
        })
        .collect()
}

fn majority<S: Copy + PartialEq>(window: &[S]) -> S {
    let mut best = window[0];
    let mut best_count = 0;
    for (i, s) in window.iter().enumerate() {
        if window[..i].contains(s) {
            continue;
        }
        let count = window.iter().filter(|x| *x == s).count();
        if count > best_count {
            best = *s;
            best_count = count;
        }
    }
    best
}

/// Consecutive equal statuses merged into one.
pub fn merge_duplicates<S: Copy + PartialEq>(samples: &[S]) -> Vec<S> {
    let mut merged: Vec<S> = Vec::with_capacity(samples.len());
    for &s in samples {
        if merged.last() != Some(&s) {
            merged.push(s);
        }
    }
    merged
}

/// A piece of a merged status sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment<S> {
    /// One status.
    Once(S),
    /// A cycle of statuses seen at least [`MIN_CYCLE_REPEATS`] times in a row.
    Repeated(Vec<S>),
}

/// Splits a merged sequence (no two equal neighbours) into single statuses and repetitions,
/// greedily from the start, preferring the shortest cycle.
pub fn segments<S: Copy + PartialEq>(merged: &[S]) -> Vec<Segment<S>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < merged.len() {
        match repetition_at(merged, i) {
            Some((period, end)) => {
                out.push(Segment::Repeated(merged[i..i + period].to_vec()));
                i = end;
            }
            None => {
                out.push(Segment::Once(merged[i]));
                i += 1;
            }
        }
    }
    out
}

/// `(period, end)` of the repetition starting at `i`, if any.
fn repetition_at<S: PartialEq>(merged: &[S], i: usize) -> Option<(usize, usize)> {
    (MIN_CYCLE..=MAX_CYCLE).find_map(|period| {
        let cycle = &merged[i..(i + period).min(merged.len())];
        let distinct = (1..cycle.len()).all(|k| !cycle[..k].contains(&cycle[k]));
        if cycle.len() < period || !distinct {
            return None;
        }
        let mut end = i + period;
        while end < merged.len() && merged[end] == merged[end - period] {
            end += 1;
        }
        (end - i >= MIN_CYCLE_REPEATS * period).then_some((period, end))
    })
}

/// Joins rendered segments: "A", "A, then B", "A, then B, then C, finally D". With
/// `finally` set, the last item always takes "finally" (e.g. "finally back to the middle").
pub fn join_segments(items: &[String], finally: bool) -> String {
    let mut out = String::new();
    for (k, item) in items.iter().enumerate() {
        if k > 0 {
            let last = k + 1 == items.len();
            out.push_str(if last && (finally || k >= 2) {
                ", finally "
            } else {
                ", then "
            });
        }
        out.push_str(item);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flicker_is_absorbed_by_the_longer_neighbour() {
        let mut s = [1, 1, 1, 1, 2, 1, 1, 3, 3, 3, 3, 3, 3];
        remove_flicker(&mut s, 3);
        assert_eq!(s, [1, 1, 1, 1, 1, 1, 1, 3, 3, 3, 3, 3, 3]);
        let mut one = [4, 5, 4, 5];
        remove_flicker(&mut one, 10);
        assert!(one.iter().all(|&x| x == one[0]));
    }

    #[test]
    fn downsample_takes_window_majorities() {
        let s = [1, 2, 2, 3, 3, 3, 1];
        assert_eq!(downsample(&s, 3), vec![2, 3]);
        assert!(downsample(&s, 8).is_empty());
        assert!(downsample(&s, 0).is_empty());
    }

    #[test]
    fn alternation_becomes_a_repetition() {
        let merged = [0, 1, 2, 1, 2, 1];
        assert_eq!(
            segments(&merged),
            vec![Segment::Once(0), Segment::Repeated(vec![1, 2])]
        );
        assert_eq!(
            segments(&[1, 2, 1]),
            vec![Segment::Once(1), Segment::Once(2), Segment::Once(1)]
        );
        assert_eq!(
            segments(&[1, 2, 3, 1, 2, 3]),
            vec![Segment::Repeated(vec![1, 2, 3])]
        );
    }

    #[test]
    fn joining_words() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(join_segments(&s(&["a"]), false), "a");
        assert_eq!(join_segments(&s(&["a", "b"]), false), "a, then b");
        assert_eq!(
            join_segments(&s(&["a", "b", "c"]), false),
            "a, then b, finally c"
        );
        assert_eq!(join_segments(&s(&["a", "b"]), true), "a, finally b");
    }
}
