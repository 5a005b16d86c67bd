//! In-betweening and body-part editing on the shipped demo model: kept frames and joints come
//! back within 1e-4 (features), the rest is regenerated, a seed reproduces the edit, bad
//! requests are refused before any sampling.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::OnceLock;

use semboost_diffusion::pipeline::GeneratedMotion;
use semboost_diffusion::LoadedModel;
use semboost_diffusion::{KeepMask, Respacing, SamplerConfig, SamplerKind};
use semboost_motion::features::Features;
use semboost_motion::features::JointSet;

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/demo");
/// Kept features must come back to within this (issue #19): only the Mean/Std round trip in
/// f32 separates them from the input.
const KEPT_TOLERANCE: f32 = 1e-4;
/// Largest change of the root's per-frame step where kept and generated frames meet (m).
const ROOT_JUMP_M: f32 = 0.05;
const FRAMES: usize = 100;
const STEPS: usize = 20;

fn model() -> &'static LoadedModel {
    static MODEL: OnceLock<LoadedModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        LoadedModel::load(Path::new(DEMO), &semboost_model::test_device()).expect("demo model")
    })
}

fn sampler(seed: u64) -> SamplerConfig {
    SamplerConfig {
        kind: SamplerKind::Ddim,
        respacing: Respacing::Steps(STEPS),
        guidance_scale: Some(2.5),
        seed,
        ..SamplerConfig::default()
    }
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
        .edit(walk(), keep, text, &sampler(seed), &mut |_| {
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
        let r = model.edit(known, keep, "a person waves", &sampler(0), &mut |_| {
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
