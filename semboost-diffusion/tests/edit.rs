//! In-betweening and body-part editing on the shipped demo model: kept frames and joints come
//! back within 1e-4 (features), the rest is regenerated, a seed reproduces the edit, bad
//! requests are refused before any sampling.

mod common;

use std::ops::ControlFlow;
use std::sync::OnceLock;

use common::demo::{ddim, model};
use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_diffusion::{KeepMask, SamplerConfig};
use semboost_motion::features::Features;
use semboost_motion::features::JointSet;

/// Kept features must come back to within this (issue #19): only the Mean/Std round trip in
/// f32 separates them from the input.
const KEPT_TOLERANCE: f32 = 1e-4;
/// Largest change of the root's per-frame step where kept and generated frames meet (m).
const ROOT_JUMP_M: f32 = 0.05;
const FRAMES: usize = 100;
const STEPS: usize = 20;

fn sampler(seed: u64) -> SamplerConfig {
    ddim(STEPS, seed)
}

/// The motion every edit starts from: a walk of 100 frames.
fn walk() -> &'static Features {
    static WALK: OnceLock<Features> = OnceLock::new();
    WALK.get_or_init(|| {
        let m = model()
            .generate(
                &["a person walks forward"],
                FRAMES,
                &sampler(1),
                &mut |_| ControlFlow::Continue(()),
            )
            .expect("walk");
        m[0].features.clone()
    })
}

fn edit(keep: &KeepMask, text: &str, seed: u64) -> GeneratedMotion {
    model()
        .edit_features(walk(), keep, text, &sampler(seed), &mut |_| {
            ControlFlow::Continue(())
        })
        .expect("edit")
}

/// Largest |edited − input| over kept entries and over generated ones.
fn differences(keep: &KeepMask, edited: &Features) -> (f32, f32) {
    let input = walk();
    let (mut kept, mut free) = (0.0f32, 0.0f32);
    for t in 0..keep.frames() {
        for c in 0..keep.dim() {
            let d = (edited.row(t)[c] - input.row(t)[c]).abs();
            if keep.is_kept(t, c) {
                kept = kept.max(d);
            } else {
                free = free.max(d);
            }
        }
    }
    (kept, free)
}

#[test]
fn in_betweening_keeps_the_given_frames() {
    let keep = KeepMask::none(FRAMES, 263)
        .keep_frames(&[0..30, 70..100])
        .unwrap();
    let edited = edit(&keep, "a person turns left", 0);
    assert_eq!(edited.features.frames(), FRAMES);
    let (kept, free) = differences(&keep, &edited.features);
    eprintln!("in-betweening: kept frames differ by {kept:e}, generated ones by up to {free:.3}");
    assert!(kept <= KEPT_TOLERANCE, "kept frames changed by {kept}");
    assert!(free > 0.1, "the free frames were not regenerated");
    for t in [29, 69] {
        let j = &edited.joints;
        // The change of the root's step (a walk moves it ~6 cm per frame anyway).
        let root = ((j[t + 1][0] - j[t][0]) - (j[t][0] - j[t - 1][0])).length();
        assert!(root <= ROOT_JUMP_M, "root jumps {root:.3} m at frame {t}");
    }
}

#[test]
fn body_part_editing_keeps_the_lower_body() {
    let columns = JointSet::lower_body().feature_columns(263).unwrap();
    let keep = KeepMask::none(FRAMES, 263).keep_columns(&columns).unwrap();
    let edited = edit(&keep, "a person waves his right hand", 0);
    let (kept, free) = differences(&keep, &edited.features);
    eprintln!("lower body kept to {kept:e}, upper body changed by up to {free:.3}");
    assert!(kept <= KEPT_TOLERANCE, "kept joints changed by {kept}");
    assert!(free > 0.1, "the upper body was not regenerated");
}

#[test]
fn a_seed_reproduces_the_edit() {
    let keep = KeepMask::none(FRAMES, 263).keep_frames(&[0..50]).unwrap();
    let a = edit(&keep, "a person walks backward", 5);
    let b = edit(&keep, "a person walks backward", 5);
    let c = edit(&keep, "a person walks backward", 6);
    assert_eq!(a.features, b.features);
    assert_ne!(a.features, c.features);
}

#[test]
fn bad_edits_are_refused_before_sampling() {
    let model = model();
    let try_edit = |known: &Features, keep: &KeepMask| {
        let mut called = false;
        let r = model.edit_features(known, keep, "a person waves", &sampler(0), &mut |_| {
            called = true;
            ControlFlow::Continue(())
        });
        assert!(!called, "sampling started");
        r.err().map(|e| e.to_string()).unwrap_or_default()
    };
    let input = walk();
    let all = KeepMask::none(FRAMES, 263)
        .keep_frames(&[0..FRAMES])
        .unwrap();
    assert!(try_edit(input, &all).contains("nothing left to generate"));
    let everything = KeepMask::none(FRAMES, 263)
        .keep_columns(&[true; 263])
        .unwrap();
    assert!(try_edit(input, &everything).contains("nothing left to generate"));
    let wide = Features::zeros(FRAMES, 269);
    let keep = KeepMask::none(FRAMES, 269).keep_frames(&[0..10]).unwrap();
    assert!(try_edit(&wide, &keep).contains("269-wide"));
    let long = Features::zeros(121, 263);
    let keep = KeepMask::none(121, 263).keep_frames(&[0..10]).unwrap();
    assert!(try_edit(&long, &keep).contains("1..=120"));
    semboost_motion::assert_err!(KeepMask::none(FRAMES, 263).keep_frames(&[90..101]), Err(semboost_diffusion::DiffusionError::InvalidInput(m)) if m.contains("keep range 90-101 is empty or outside the input'"));
}

/// The walk's joints turned and moved into a world of their own: where `edit_motion` must come
/// back to.
fn walk_in_world() -> Vec<[glam::Vec3; 22]> {
    let turn = glam::Quat::from_rotation_y(1.1);
    let shift = glam::Vec3::new(2.0, 0.0, -3.0);
    let joints = semboost_motion::features::recover_from_ric(walk()).unwrap();
    joints.iter().map(|f| f.map(|p| turn * p + shift)).collect()
}

/// Largest distance over the kept frames between `source` and its own features' joints, placed
/// back in its world.
fn round_trip_error(source: &[[glam::Vec3; 22]], keep: &[std::ops::Range<usize>]) -> f64 {
    use semboost_motion::features::{features_263, recover_from_ric_extended_f64, WorldFrame};
    let world = WorldFrame::of_clip(source).unwrap();
    let back = world.to_world(&recover_from_ric_extended_f64(
        &features_263(source).unwrap(),
    ));
    keep.iter()
        .flat_map(|r| r.clone())
        .flat_map(|t| (0..22).map(move |j| (t, j)))
        .map(|(t, j)| (back[t][j] - source[t][j].as_dvec3()).length())
        .fold(0.0, f64::max)
}

/// Per-frame speed (m/frame) of every joint: `speeds[t]` is frame t → t + 1.
fn peak_speeds(joints: &[[glam::Vec3; 22]]) -> Vec<f32> {
    joints
        .windows(2)
        .map(|w| {
            (0..22)
                .map(|j| (w[1][j] - w[0][j]).length())
                .fold(0.0, f32::max)
        })
        .collect()
}

#[test]
fn edit_motion_comes_back_in_the_sources_world() {
    use semboost_diffusion::pipeline::{EditRequest, EditSource};
    let source = walk_in_world();
    let keep = [0..40, 80..FRAMES];
    let request = EditRequest {
        text: "a person jumps",
        keep_frames: &keep,
        keep_joints: None,
    };
    let edited = model()
        .edit_motion(
            &EditSource::Joints {
                joints: source.clone(),
                rotations: None,
            },
            &request,
            &sampler(0),
            &mut |_| ControlFlow::Continue(()),
        )
        .expect("edit");
    let joints = &edited.motion.joints;
    assert_eq!(joints.len(), FRAMES);
    let kept_error = keep
        .iter()
        .flat_map(|r| r.clone())
        .flat_map(|t| (0..22).map(move |j| (t, j)))
        .map(|(t, j)| (joints[t][j] - source[t][j]).length())
        .fold(0.0, f32::max);
    let free_change = (45..75)
        .map(|t| (joints[t][0] - source[t][0]).length())
        .fold(0.0, f32::max);
    let speeds = peak_speeds(joints);
    let mut inside: Vec<f32> = speeds
        .iter()
        .enumerate()
        .filter(|(t, _)| {
            keep.iter()
                .all(|r| t.abs_diff(r.start) > 3 && t.abs_diff(r.end) > 3)
        })
        .map(|(_, s)| *s)
        .collect();
    inside.sort_by(f32::total_cmp);
    let p99 = inside[(inside.len() * 99) / 100];
    let seam = [39usize, 79]
        .iter()
        .flat_map(|&s| s.saturating_sub(3)..(s + 4).min(FRAMES - 1))
        .map(|t| speeds[t])
        .fold(0.0, f32::max);
    eprintln!(
        "kept frames within {kept_error:e} m; splice corrected up to {:.4} m (mean {:.4}); pelvis in 45..75 moved up to {free_change:.3} m; seam peak speed {seam:.4} vs p99 inside {p99:.4} m/frame",
        edited.splice.max_kept_correction_m, edited.splice.mean_kept_correction_m
    );
    assert!(kept_error <= 1e-3, "kept frames moved by {kept_error} m");
    // Before the splice, the kept frames recovered from the edit are as far from the source as
    // the source's own features put them (its bones are not the target skeleton's): the
    // regenerated middle arrived where frame 80 is. Without the root path
    // (inpainting alone) it missed by 1.95 m on this seed.
    let round_trip = round_trip_error(&source, &keep);
    assert!(
        edited.splice.max_kept_correction_m <= round_trip + 5e-3,
        "the edit's kept frames were {:.3} m off, the source's own features {round_trip:.3} m",
        edited.splice.max_kept_correction_m
    );
    assert!(seam <= 1.5 * p99, "seam speed {seam} vs {p99} inside");
}
