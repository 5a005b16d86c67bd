//! Validation of a HumanML3D-layout directory (`semboost dataset check`): counts clips,
//! captions, frames and hours, and lists every problem found (missing files, wrong shapes,
//! NaN/Inf, malformed captions, inconsistent frame counts, clips in no split).

use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::error::DatasetError;
use super::layout::{DatasetLayout, FeatureSet, Split};
use super::reader::{parse_id_list, read_captions};
use crate::io::npy::{self, NpyArray, NpyReader};
use crate::skeleton::{FPS, JOINTS};

/// One problem found in a dataset directory.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Problem {
    pub path: PathBuf,
    pub message: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

/// Number of ids in one split file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SplitCount {
    /// `train`, `val`, `test` or `all`.
    pub name: String,
    pub clips: usize,
}

/// What [`check_dataset`] found.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CheckReport {
    pub root: PathBuf,
    /// Clip ids found (split files and the clip directories together).
    pub clips: usize,
    /// Caption lines over all clips.
    pub captions: usize,
    /// Motion frames over all clips (joint frames; feature rows when joints are missing).
    pub frames: usize,
    /// `frames / 20 / 3600`.
    pub hours: f64,
    /// Clips per split file that exists (train, val, test, all order).
    pub splits: Vec<SplitCount>,
    pub has_rotations: bool,
    pub has_269: bool,
    pub problems: Vec<Problem>,
}

impl CheckReport {
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Largest plausible joint coordinate.
const MAX_ABS_COORD_M: f32 = 1.0e4; // metres; anything larger is corrupt data, not a motion

/// How far a stored quaternion may be from unit length (float32 files written by numpy).
const UNIT_QUAT_TOLERANCE: f32 = 1e-3;

/// Checks the dataset at `root`. Only a missing or unreadable root is an error; everything
/// else becomes a [`Problem`]. Clips are checked in parallel over the machine's cores.
pub fn check_dataset(root: &Path) -> Result<CheckReport, DatasetError> {
    check_dataset_with_progress(root, &|_, _| {})
}

/// [`check_dataset`] that calls `progress(done, total)` as clips are checked (from worker
/// threads, so the callback must be `Sync`).
pub fn check_dataset_with_progress(
    root: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CheckReport, DatasetError> {
    if !root.is_dir() {
        return Err(DatasetError::invalid(root, "not a directory"));
    }
    let layout = DatasetLayout::new(root);
    let mut report = CheckReport {
        root: root.to_path_buf(),
        ..Default::default()
    };
    report.has_rotations = layout.rotations_dir().is_dir();
    report.has_269 = layout.features_dir(FeatureSet::Rot269).is_dir();

    let in_splits = check_splits(&layout, &mut report);
    check_stats(&layout, FeatureSet::Hml263, true, &mut report.problems);
    if report.has_269 {
        check_stats(&layout, FeatureSet::Rot269, false, &mut report.problems);
    }
    let ids = collect_ids(&layout, &in_splits, &mut report.problems)?;
    report.clips = ids.len();

    let ids: Vec<&String> = ids.iter().collect();
    let done = AtomicUsize::new(0);
    let total = ids.len();
    let outcomes = parallel_map(&ids, ClipBuffers::default, |buffers, id| {
        let outcome = check_clip(&layout, id, report.has_rotations, report.has_269, buffers);
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        outcome
    });
    for (id, outcome) in ids.iter().zip(outcomes) {
        report.captions += outcome.captions;
        report.frames += outcome.frames;
        report.problems.extend(outcome.problems);
        if !in_splits.is_empty() && !in_splits.contains(*id) {
            let message = format!("clip {id} is in no split file");
            report.problems.push(Problem {
                path: layout.root.clone(),
                message,
            });
        }
    }
    report.hours = report.frames as f64 / FPS as f64 / 3600.0;
    Ok(report)
}

/// Reads the split files; returns the union of the ids they list.
fn check_splits(layout: &DatasetLayout, report: &mut CheckReport) -> HashSet<String> {
    let mut union = HashSet::new();
    for split in Split::ALL {
        let path = layout.split(split);
        match crate::io::read_text(&path) {
            Ok(text) => {
                let ids = parse_id_list(&text);
                let unique: BTreeSet<&String> = ids.iter().collect();
                if unique.len() != ids.len() {
                    let message = format!("{} duplicate ids", ids.len() - unique.len());
                    report.problems.push(Problem {
                        path: path.clone(),
                        message,
                    });
                }
                report.splits.push(SplitCount {
                    name: split.file_name().trim_end_matches(".txt").into(),
                    clips: ids.len(),
                });
                union.extend(ids);
            }
            Err(e) => report.problems.push(Problem {
                path,
                message: format!("cannot read: {e}"),
            }),
        }
    }
    union
}

fn check_stats(
    layout: &DatasetLayout,
    set: FeatureSet,
    required: bool,
    problems: &mut Vec<Problem>,
) {
    for (path, is_std) in [(layout.mean(set), false), (layout.std(set), true)] {
        if !path.exists() {
            if required {
                problems.push(Problem {
                    path,
                    message: "missing".into(),
                });
            }
            continue;
        }
        match npy::read_array(&path) {
            Err(e) => problems.push(Problem {
                path,
                message: e.problem.to_string(),
            }),
            Ok(a) if a.shape != [set.dim()] => {
                let message = format!("shape {:?}, expected ({},)", a.shape, set.dim());
                problems.push(Problem { path, message });
            }
            Ok(a) if is_std && a.data.iter().any(|&s| s <= 0.0) => problems.push(Problem {
                path,
                message: "std has zero or negative entries".into(),
            }),
            Ok(_) => {}
        }
    }
}

/// Every clip id: from the split files and from the stems in the clip directories.
fn collect_ids(
    layout: &DatasetLayout,
    in_splits: &HashSet<String>,
    problems: &mut Vec<Problem>,
) -> Result<Vec<String>, DatasetError> {
    let mut ids = in_splits.clone();
    let dirs = [
        (layout.joints_dir(), "npy"),
        (layout.features_dir(FeatureSet::Hml263), "npy"),
        (layout.texts_dir(), "txt"),
    ];
    for (dir, ext) in dirs {
        match std::fs::read_dir(&dir) {
            Ok(entries) => {
                for entry in entries {
                    let entry = entry.map_err(|e| DatasetError::io(&dir, e))?;
                    let path = entry.path();
                    if path.extension().and_then(|e| e.to_str()) == Some(ext) {
                        if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                            if !ids.contains(stem) {
                                ids.insert(stem.to_string());
                            }
                        }
                    }
                }
            }
            Err(_) => problems.push(Problem {
                path: dir,
                message: "missing directory".into(),
            }),
        }
    }
    let mut ids: Vec<String> = ids.into_iter().collect();
    ids.sort_unstable();
    Ok(ids)
}

/// One worker's reusable buffers: clips are checked without allocating per file.
#[derive(Default)]
struct ClipBuffers {
    reader: NpyReader,
    joints: NpyArray,
    features: NpyArray,
    /// Rotations, then the 269 features.
    other: NpyArray,
}

#[derive(Default)]
struct ClipOutcome {
    captions: usize,
    frames: usize,
    problems: Vec<Problem>,
}

fn check_clip(
    layout: &DatasetLayout,
    id: &str,
    rotations: bool,
    has_269: bool,
    buffers: &mut ClipBuffers,
) -> ClipOutcome {
    let mut out = ClipOutcome::default();
    let ClipBuffers {
        reader,
        joints: joints_array,
        features: features_array,
        other,
    } = buffers;
    let joints = check_npy(
        &layout.joints(id),
        reader,
        joints_array,
        &mut out.problems,
        |s| (s.len() == 3 && s[1] == JOINTS && s[2] == 3).then_some(s[0]),
        "(T, 22, 3)",
    );
    let features = check_npy(
        &layout.features(FeatureSet::Hml263, id),
        reader,
        features_array,
        &mut out.problems,
        |s| (s.len() == 2 && s[1] == FeatureSet::Hml263.dim()).then_some(s[0]),
        "(T, 263)",
    );
    if let (Some(jt), Some(ft)) = (joints, features) {
        // HumanML3D stores joints recovered from the features (same count); raw joints have one more.
        if jt != ft && jt != ft + 1 {
            let message = format!("{jt} joint frames but {ft} feature rows");
            out.problems.push(Problem {
                path: layout.joints(id),
                message,
            });
        }
    }
    if let Some(jt) = joints {
        // Branch-free maximum first (vectorises); the value is searched only when one is off.
        let largest = joints_array.data.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        if largest > MAX_ABS_COORD_M {
            if let Some(v) = joints_array.data.iter().find(|v| v.abs() > MAX_ABS_COORD_M) {
                let message = format!("implausible coordinate {v} m");
                out.problems.push(Problem {
                    path: layout.joints(id),
                    message,
                });
            }
        }
        if jt < 2 {
            out.problems.push(Problem {
                path: layout.joints(id),
                message: format!("only {jt} frames"),
            });
        }
    }
    out.frames = joints.or(features).unwrap_or(0);
    if rotations {
        check_rotations(layout, id, joints, reader, other, &mut out.problems);
    }
    if has_269 {
        let path = layout.features(FeatureSet::Rot269, id);
        let f269 = check_npy(
            &path,
            reader,
            other,
            &mut out.problems,
            |s| (s.len() == 2 && s[1] == FeatureSet::Rot269.dim()).then_some(s[0]),
            "(T, 269)",
        );
        if let (Some(a), Some(b)) = (f269, features) {
            if a != b {
                let message = format!("{a} rows but new_joint_vecs has {b}");
                out.problems.push(Problem { path, message });
            }
        }
    }
    check_texts(layout, id, out.frames, &mut out);
    out
}

fn check_rotations(
    layout: &DatasetLayout,
    id: &str,
    joint_frames: Option<usize>,
    reader: &mut NpyReader,
    a: &mut NpyArray,
    problems: &mut Vec<Problem>,
) {
    let path = layout.rotations(id);
    let Some(t) = check_npy(
        &path,
        reader,
        a,
        problems,
        |s| (s.len() == 3 && s[1] == JOINTS && s[2] == 4).then_some(s[0]),
        "(T, 22, 4)",
    ) else {
        return;
    };
    if let Some(jt) = joint_frames {
        if t != jt && t != jt + 1 {
            problems.push(Problem {
                path: path.clone(),
                message: format!("{t} frames but new_joints has {jt}"),
            });
        }
    }
    let off_unit = a.data.chunks_exact(4).position(|q| {
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        (n - 1.0).abs() > UNIT_QUAT_TOLERANCE
    });
    if let Some(i) = off_unit {
        let message = format!(
            "quaternion at frame {}, joint {} is not unit length",
            i / JOINTS,
            i % JOINTS
        );
        problems.push(Problem { path, message });
    }
}

fn check_texts(layout: &DatasetLayout, id: &str, frames: usize, out: &mut ClipOutcome) {
    let path = layout.text(id);
    match read_captions(&path) {
        Err(DatasetError::Io { error, .. }) if error.kind() == std::io::ErrorKind::NotFound => {
            out.problems.push(Problem {
                path,
                message: "missing".into(),
            })
        }
        Err(e) => {
            let message = strip_path(&e.to_string(), &path);
            out.problems.push(Problem { path, message })
        }
        Ok(captions) => {
            if captions.is_empty() {
                out.problems.push(Problem {
                    path: path.clone(),
                    message: "no captions".into(),
                });
            }
            let duration = frames as f64 / FPS as f64;
            for (k, c) in captions.iter().enumerate() {
                if c.text.trim().is_empty() {
                    out.problems.push(Problem {
                        path: path.clone(),
                        message: format!("caption {} is empty", k + 1),
                    });
                }
                if !c.is_whole_clip() && (c.start < 0.0 || c.end <= c.start || c.start >= duration)
                {
                    let message = format!(
                        "caption {} has times {}..{} s outside the clip's {duration:.2} s",
                        k + 1,
                        c.start,
                        c.end
                    );
                    out.problems.push(Problem {
                        path: path.clone(),
                        message,
                    });
                }
            }
            out.captions = captions.len();
        }
    }
}

/// Reads `path` into `array`, records a problem if it is missing, unreadable or the wrong
/// shape, and returns the leading dimension.
fn check_npy(
    path: &Path,
    reader: &mut NpyReader,
    array: &mut NpyArray,
    problems: &mut Vec<Problem>,
    leading: impl Fn(&[usize]) -> Option<usize>,
    expected: &str,
) -> Option<usize> {
    if let Err(e) = reader.read_into(path, array) {
        let message = match &e.problem {
            npy::NpyProblem::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
                "missing".to_string()
            }
            p => p.to_string(),
        };
        problems.push(Problem {
            path: path.to_path_buf(),
            message,
        });
        return None;
    }
    match leading(&array.shape) {
        Some(t) if t > 0 => Some(t),
        _ => {
            let message = format!("shape {:?}, expected {expected} with T ≥ 1", array.shape);
            problems.push(Problem {
                path: path.to_path_buf(),
                message,
            });
            None
        }
    }
}

fn strip_path(message: &str, path: &Path) -> String {
    let prefix = format!("{}", path.display());
    message
        .strip_prefix(&prefix)
        .map(|m| m.trim_start_matches([':', ' ']).to_string())
        .unwrap_or_else(|| message.into())
}

/// Maps `f` over `items` on all cores, keeping the order; each worker thread gets its own
/// state from `init` (reusable buffers).
fn parallel_map<T: Sync, S, R: Send>(
    items: &[T],
    init: impl Fn() -> S + Sync,
    f: impl Fn(&mut S, &T) -> R + Sync,
) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len().max(1));
    let chunk = items.len().div_ceil(threads).max(1);
    let (init, f) = (&init, &f);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|c| {
                scope.spawn(move || {
                    let mut state = init();
                    c.iter().map(|item| f(&mut state, item)).collect::<Vec<R>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    })
}
