//! Enhancing a whole HumanML3D-layout dataset (issue #3, `semboost enhance --dataset`): a copy of
//! the dataset whose `texts/ID.txt` keep every original caption line first and add the enhanced
//! variants after them, in the same `caption#tokens#start#end` format.
//!
//! Clips are streamed one at a time (memory does not grow with the dataset). The copy is built in
//! a hidden temporary directory beside the output and renamed into place only when every clip
//! went through, so an error never leaves a half-written dataset. Timed captions are described
//! on their own crop (`int(start·20) .. int(end·20)`, as the reference loader crops them).
//!
//! With `augment_rotations`, every clip also gets copies turned by 90°, 180° and 270° about +Y
//! (`ID_rot90`, …) with their own captions — the compass words change, the body-relative ones do
//! not — listed in the same split files as their source. Their 263 features are the source's
//! (HumanML3D features are canonicalised to the initial facing, so a turn leaves them unchanged);
//! their 269 features are those 263 features with the turned rotations (root slot = new heading).
//! `Mean`/`Std` files are copied unchanged: recompute the 269 statistics when training on an
//! augmented copy, whose root-heading slot is spread wider than the source's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};

use super::{
    caption, describe, Description, EnhanceConfig, EnhanceError, EnhanceWarning, HeadRestEstimate,
};
use semboost_motion::augment::{rotate_joints, rotate_rotations, QuarterTurn};
use semboost_motion::dataset::{
    Caption, Dataset, DatasetError, DatasetLayout, DatasetWriter, FeatureSet, Split,
};
use semboost_motion::features::{
    combine_263_and_rotations, initial_facing_rotation, recover_from_ric,
};
use semboost_motion::io::atomic::atomic_write_bytes;
use semboost_motion::io::motion_npy;
use semboost_motion::skeleton::{FPS, JOINTS};

/// The turned copies written by `--augment-rotations` (the source itself is the 0° copy).
const ROTATED_COPIES: [QuarterTurn; 3] =
    [QuarterTurn::Deg90, QuarterTurn::Deg180, QuarterTurn::Deg270];

/// Which motion of a clip its statuses are read from, so that an enhanced caption's compass
/// words are those of the motion the model is shown (issue #37).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum DescribeFrame {
    /// `new_joints/ID.npy` as stored (with `new_joint_rots/`): HumanML3D's are the canonical
    /// motion of its features; `semboost synth` stores the generated world motion (random start
    /// heading), which 269 features keep in their root slot.
    #[default]
    Joints,
    /// The motion the 263 features carry: `recover_from_ric(new_joint_vecs/ID.npy)`, facing +Z
    /// at frame 0 from the origin (T − 1 frames), with the rotations turned into that frame. What
    /// a 263 model learns from, so "moves to the north" is its forward.
    Features263,
}

/// How to enhance a dataset.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DatasetOptions {
    pub config: EnhanceConfig,
    /// Which motion the statuses are read from.
    pub frame: DescribeFrame,
    /// Also write 90°/180°/270° rotated copies of every clip (only with
    /// [`DescribeFrame::Joints`]: a turn leaves the 263 features, and so their captions, as
    /// they are).
    pub augment_rotations: bool,
    /// Before enhancing, estimate the neutral neck→head direction of the dataset's skeleton
    /// (a first pass over every clip, see [`HeadRestEstimate`]) and use it for clips without
    /// rotations instead of `config.head_rest_direction`.
    pub estimate_head_rest: bool,
}

/// A failed dataset enhancement; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetEnhanceError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Npy(#[from] semboost_motion::io::npy::NpyError),
    #[error("{}: {source}", path.display())]
    Clip { path: PathBuf, source: EnhanceError },
    /// The output directory holds files (`semboost_motion::io::check_new_dataset_dir`).
    #[error(transparent)]
    OutputExists(#[from] semboost_motion::io::OutputError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: no clips (expected new_joints/*.npy)", .0.display())]
    NoClips(PathBuf),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetEnhanceError + '_ {
    move |source| DatasetEnhanceError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What a dataset enhancement did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct DatasetSummary {
    /// Source clips written.
    pub clips: usize,
    /// Rotated copies written.
    pub rotated_copies: usize,
    /// Caption lines that got an enhanced variant.
    pub captions_enhanced: usize,
    /// Caption lines left without one (see `skipped`).
    pub captions_unchanged: usize,
    /// Words added, per part name.
    pub words_added: BTreeMap<String, usize>,
    /// Why a part or file was left out, with how often.
    pub skipped: BTreeMap<String, usize>,
    /// Things worth knowing that did not stop a part (e.g. head from positions only).
    pub notes: BTreeMap<String, usize>,
    /// The neutral neck→head direction (body coordinates) used for positions-only heads.
    pub head_rest_direction: [f32; 3],
}

impl DatasetSummary {
    fn count(map: &mut BTreeMap<String, usize>, key: String, n: usize) {
        *map.entry(key).or_default() += n;
    }

    fn record(&mut self, description: &Description, step: usize, parts: &[super::Part]) {
        for warning in &description.warnings {
            match warning {
                EnhanceWarning::ClipTooShort { .. } => {
                    for part in parts {
                        let reason =
                            format!("{part}: clip or caption crop shorter than {step} frames");
                        Self::count(&mut self.skipped, reason, 1);
                    }
                }
                EnhanceWarning::PartSkipped { part, reason } => {
                    Self::count(&mut self.skipped, format!("{part}: {reason}"), 1)
                }
                EnhanceWarning::HeadFromPositions => Self::count(
                    &mut self.notes,
                    "head: positions only (no new_joint_rots)".into(),
                    1,
                ),
            }
        }
        for part in &description.parts {
            Self::count(&mut self.words_added, part.part.name().into(), part.words());
        }
    }
}

/// Ids of the clips of a dataset: the `new_joints/*.npy` file stems, sorted.
pub fn clip_ids(root: &Path) -> Result<Vec<String>, DatasetEnhanceError> {
    let dir = DatasetLayout::new(root).joints_dir();
    let mut ids = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(io_error(&dir))? {
        let path = entry.map_err(io_error(&dir))?.path();
        if path.extension().is_some_and(|e| e == "npy") {
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                ids.push(stem.to_string());
            }
        }
    }
    ids.sort();
    Ok(ids)
}

/// Writes the enhanced copy of the dataset at `src` to `out` (which must not exist, or be an
/// empty directory). `progress(done, total, id)` is called after each source clip.
pub fn enhance_dataset(
    src: &Path,
    out: &Path,
    options: &DatasetOptions,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<DatasetSummary, DatasetEnhanceError> {
    options
        .config
        .validate()
        .map_err(|source| DatasetEnhanceError::Clip {
            path: src.to_path_buf(),
            source,
        })?;
    if options.augment_rotations && options.frame == DescribeFrame::Features263 {
        return Err(DatasetEnhanceError::Clip {
            path: src.to_path_buf(),
            source: EnhanceError::Config(
                "rotated copies need the stored joints' frame: a turn leaves the 263 features (and so captions read from them) unchanged".into(),
            ),
        });
    }
    check_output(out)?;
    let dataset = Dataset::open(src)?;
    let ids = clip_ids(src)?;
    if ids.is_empty() {
        return Err(DatasetEnhanceError::NoClips(src.to_path_buf()));
    }
    let tmp = temp_dir_for(out);
    // Listed so that Ctrl-C removes the half-written copy (semboost_motion::io::temp).
    let _listed = semboost_motion::io::temp::track(&tmp);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io_error(&tmp))?;
    }
    let mut options = options.clone();
    if options.estimate_head_rest {
        options.config.head_rest_direction = estimate_head_rest(&dataset, &ids)?;
    }
    let options = &options;
    let result = (|| {
        let writer = DatasetWriter::create(&tmp)?;
        let mut summary = DatasetSummary {
            head_rest_direction: options.config.head_rest_direction.to_array(),
            ..DatasetSummary::default()
        };
        for (k, id) in ids.iter().enumerate() {
            enhance_clip(&dataset, &writer, id, options, &mut summary)?;
            progress(k + 1, ids.len(), id);
        }
        copy_top_level(&dataset, &writer, options)?;
        remove_unused_dirs(&writer)?;
        Ok(summary)
    })();
    match result {
        Ok(summary) => {
            if out.exists() {
                std::fs::remove_dir(out).map_err(io_error(out))?;
            }
            std::fs::rename(&tmp, out).map_err(io_error(out))?;
            Ok(summary)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}

/// The mean neck→head direction over every clip of the dataset.
fn estimate_head_rest(dataset: &Dataset, ids: &[String]) -> Result<Vec3, DatasetEnhanceError> {
    let mut estimate = HeadRestEstimate::default();
    for id in ids {
        estimate.add_clip(&dataset.joints(id)?);
    }
    estimate
        .direction()
        .ok_or_else(|| DatasetEnhanceError::Clip {
            path: dataset.layout().joints_dir(),
            source: EnhanceError::Config(
                "no neck→head direction to estimate the head rest from".into(),
            ),
        })
}

fn check_output(out: &Path) -> Result<(), DatasetEnhanceError> {
    Ok(semboost_motion::io::check_new_dataset_dir(out)?)
}

/// `parent/.name.tmp-PID`: beside the output so the final rename stays on one filesystem.
fn temp_dir_for(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match out.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// One source clip (and its rotated copies).
fn enhance_clip(
    dataset: &Dataset,
    writer: &DatasetWriter,
    id: &str,
    options: &DatasetOptions,
    summary: &mut DatasetSummary,
) -> Result<(), DatasetEnhanceError> {
    let src = dataset.layout();
    let dst = writer.layout();
    let joints = dataset.joints(id)?;
    let rotations = match src.rotations(id).exists() {
        true => Some(dataset.rotations(id)?),
        false => None,
    };
    let (described, described_rotations) = match options.frame {
        DescribeFrame::Joints => (joints.clone(), rotations.clone()),
        DescribeFrame::Features263 => motion_of_263(dataset, id, &joints, rotations.as_deref())?,
    };
    let captions = match src.text(id).exists() {
        true => dataset.captions(id)?,
        false => {
            DatasetSummary::count(&mut summary.skipped, "clip: no texts/ID.txt".into(), 1);
            Vec::new()
        }
    };
    copy_file(&src.joints(id), &dst.joints(id))?;
    for set in [FeatureSet::Hml263, FeatureSet::Rot269] {
        if src.features(set, id).exists() {
            // Read (shape, width, finiteness) before copying: a corrupt file is an error naming
            // it, not a verbatim copy into the enhanced dataset.
            dataset.features(set, id)?;
            copy_file(&src.features(set, id), &dst.features(set, id))?;
        }
    }
    copy_if_exists(&src.rotations(id), &dst.rotations(id))?;
    let lines = enhanced_lines(
        &captions,
        &described,
        described_rotations.as_deref(),
        options,
        summary,
    )
    .map_err(|source| DatasetEnhanceError::Clip {
        path: src.joints(id),
        source,
    })?;
    if src.text(id).exists() {
        writer.write_captions(id, &lines)?;
    }
    summary.clips += 1;
    if !options.augment_rotations {
        return Ok(());
    }
    for turn in ROTATED_COPIES {
        let rid = rotated_id(id, turn.degrees());
        let turned = rotate_joints(&joints, turn);
        let turned_rots = rotations.as_deref().map(|r| rotate_rotations(r, turn));
        motion_npy::write_joints(&dst.joints(&rid), &turned)?;
        if let Some(r) = &turned_rots {
            motion_npy::write_rotations(&dst.rotations(&rid), r)?;
        }
        copy_if_exists(
            &src.features(FeatureSet::Hml263, id),
            &dst.features(FeatureSet::Hml263, &rid),
        )?;
        if src.features(FeatureSet::Rot269, id).exists() {
            write_rotated_269(dataset, writer, id, &rid, turned_rots.as_deref(), summary)?;
        }
        let lines = enhanced_lines(&captions, &turned, turned_rots.as_deref(), options, summary)
            .map_err(|source| DatasetEnhanceError::Clip {
                path: src.joints(id),
                source,
            })?;
        if src.text(id).exists() {
            writer.write_captions(&rid, &lines)?;
        }
        summary.rotated_copies += 1;
    }
    Ok(())
}

/// The motion the clip's 263 features carry (`recover_from_ric`, canonical: frame 0 faces +Z
/// from the origin) and its rotations turned into that frame: the root's world rotation gets the
/// turn that brings frame 0's facing (the hips-and-shoulders rule of `process_file`) to +Z; the
/// other joints' rotations are parent-relative and stay. Both are `T − 1` frames, as the
/// features' rows.
fn motion_of_263(
    dataset: &Dataset,
    id: &str,
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
) -> Result<(Vec<[Vec3; JOINTS]>, Option<Vec<[Quat; JOINTS]>>), DatasetEnhanceError> {
    let path = dataset.layout().features(FeatureSet::Hml263, id);
    let clip_error = |source: EnhanceError| DatasetEnhanceError::Clip {
        path: path.clone(),
        source,
    };
    if !path.exists() {
        return Err(clip_error(EnhanceError::Config(
            "captions in the 263 features' frame need new_joint_vecs/ID.npy".into(),
        )));
    }
    let features = dataset.features(FeatureSet::Hml263, id)?;
    let canonical =
        recover_from_ric(&features).map_err(|e| clip_error(EnhanceError::Config(e.to_string())))?;
    let Some(rotations) = rotations else {
        return Ok((canonical, None));
    };
    let first = joints
        .first()
        .ok_or_else(|| clip_error(EnhanceError::Empty))?;
    let turn = initial_facing_rotation(&first.map(|p| p.as_dvec3()))
        .map_err(|e| clip_error(EnhanceError::Config(e.to_string())))?
        .as_quat();
    let turned = rotations
        .iter()
        .take(canonical.len())
        .map(|frame| {
            let mut frame = *frame;
            frame[0] = (turn * frame[0]).normalize();
            frame
        })
        .collect();
    Ok((canonical, Some(turned)))
}

/// The 269 features of a rotated copy: the source's 263 features (unchanged by a turn) with the
/// turned rotations, whose root slot carries the new heading.
fn write_rotated_269(
    dataset: &Dataset,
    writer: &DatasetWriter,
    id: &str,
    rid: &str,
    turned_rots: Option<&[[Quat; JOINTS]]>,
    summary: &mut DatasetSummary,
) -> Result<(), DatasetEnhanceError> {
    let skip = |summary: &mut DatasetSummary, why: &str| {
        let reason = format!("rotated copy: new_joint_vecs_269 not written ({why})");
        DatasetSummary::count(&mut summary.skipped, reason, 1);
    };
    let Some(rotations) = turned_rots else {
        skip(summary, "no new_joint_rots");
        return Ok(());
    };
    if !dataset.layout().features(FeatureSet::Hml263, id).exists() {
        skip(summary, "no new_joint_vecs");
        return Ok(());
    }
    let f263 = dataset.features(FeatureSet::Hml263, id)?;
    if rotations.len() < f263.frames() {
        skip(summary, "fewer rotation frames than feature rows");
        return Ok(());
    }
    let f269 = combine_263_and_rotations(&f263, rotations);
    motion_npy::write_features(&writer.layout().features(FeatureSet::Rot269, rid), &f269)?;
    Ok(())
}

/// The id of the copy of `id` turned by `degrees`.
pub fn rotated_id(id: &str, degrees: u32) -> String {
    format!("{id}_rot{degrees}")
}

/// Original caption lines first, then one enhanced variant per caption that got a description.
pub fn enhanced_lines(
    captions: &[Caption],
    joints: &[[Vec3; JOINTS]],
    rotations: Option<&[[Quat; JOINTS]]>,
    options: &DatasetOptions,
    summary: &mut DatasetSummary,
) -> Result<Vec<Caption>, EnhanceError> {
    let config = &options.config;
    let mut whole: Option<Description> = None;
    let mut enhanced = Vec::new();
    for c in captions {
        let description = if c.is_whole_clip() {
            match &whole {
                Some(d) => d.clone(),
                None => whole.insert(describe(joints, rotations, config)?).clone(),
            }
        } else {
            let start = ((c.start * FPS as f64) as usize).min(joints.len());
            let end = ((c.end * FPS as f64) as usize).min(joints.len());
            if start >= end {
                DatasetSummary::count(
                    &mut summary.skipped,
                    "caption: crop outside the clip".into(),
                    1,
                );
                summary.captions_unchanged += 1;
                continue;
            }
            describe(
                &joints[start..end],
                rotations.map(|r| &r[start..end]),
                config,
            )?
        };
        summary.record(&description, config.step, &config.parts);
        match description.sentence() {
            Some(sentence) => {
                let mut tokens = c.tokens.clone();
                tokens.extend(caption::tokens(&sentence));
                enhanced.push(Caption {
                    text: caption::append_sentence(&c.text, &sentence),
                    tokens,
                    start: c.start,
                    end: c.end,
                });
                summary.captions_enhanced += 1;
            }
            None => summary.captions_unchanged += 1,
        }
    }
    Ok(captions.iter().cloned().chain(enhanced).collect())
}

/// Statistics copied as they are; split files list each rotated copy after its source.
fn copy_top_level(
    dataset: &Dataset,
    writer: &DatasetWriter,
    options: &DatasetOptions,
) -> Result<(), DatasetEnhanceError> {
    let (src, dst) = (dataset.layout(), writer.layout());
    for set in [FeatureSet::Hml263, FeatureSet::Rot269] {
        copy_if_exists(&src.mean(set), &dst.mean(set))?;
        copy_if_exists(&src.std(set), &dst.std(set))?;
    }
    for split in Split::ALL {
        if !src.split(split).exists() {
            continue;
        }
        let mut ids = Vec::new();
        for id in dataset.split_ids(split)? {
            if options.augment_rotations {
                let copies: Vec<String> = ROTATED_COPIES
                    .iter()
                    .map(|t| rotated_id(&id, t.degrees()))
                    .collect();
                ids.push(id);
                ids.extend(copies);
            } else {
                ids.push(id);
            }
        }
        writer.write_split(split, &ids)?;
    }
    Ok(())
}

/// The writer creates every optional directory; drop those the source did not fill, so the copy
/// has the source's layout.
fn remove_unused_dirs(writer: &DatasetWriter) -> Result<(), DatasetEnhanceError> {
    let layout = writer.layout();
    for dir in [
        layout.rotations_dir(),
        layout.features_dir(FeatureSet::Rot269),
    ] {
        let empty = std::fs::read_dir(&dir)
            .map_err(io_error(&dir))?
            .next()
            .is_none();
        if empty {
            std::fs::remove_dir(&dir).map_err(io_error(&dir))?;
        }
    }
    Ok(())
}

fn copy_if_exists(from: &Path, to: &Path) -> Result<(), DatasetEnhanceError> {
    if from.exists() {
        copy_file(from, to)?;
    }
    Ok(())
}

/// Copies one file (atomically, like every other output).
fn copy_file(from: &Path, to: &Path) -> Result<(), DatasetEnhanceError> {
    let bytes = std::fs::read(from).map_err(io_error(from))?;
    atomic_write_bytes(to, &bytes).map_err(io_error(to))
}
