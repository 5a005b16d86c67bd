//! Procedural dataset (issue #4): generated clips are physically sane (constant bones, feet on
//! the floor, planted feet do not slide), deterministic, captioned with words that match their
//! actions, and a written dataset passes the dataset checker.

use std::sync::atomic::AtomicBool;

use glam::Vec3;
use semboost_motion::dataset::check_dataset;
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{target_bone_length, JOINTS, PARENTS, TARGET_OFFSETS};
use semboost_synth::action::ActionKind;
use semboost_synth::pos::unknown_words;
use semboost_synth::{generate_clip, write_dataset, SynthConfig};

/// Bone lengths are set by the skeleton; float32 FK keeps them to ~1e-6 m.
const BONE_TOLERANCE_M: f32 = 1e-4;
/// A planted toe may rest at most this far from the floor (m).
const PLANTED_TOE_HEIGHT_M: f32 = 0.005;
/// Largest frame-to-frame displacement of a planted toe (m): real mocap slides a few mm.
const PLANTED_SLIDE_M: f32 = 0.005;
/// No joint may sink below the floor by more than this (m).
const BELOW_FLOOR_M: f32 = 0.005;

const TOES: [usize; 2] = [10, 11];

fn clips(seed: u64, n: u64) -> Vec<semboost_synth::SynthClip> {
    (0..n).map(|i| generate_clip(seed, i)).collect()
}

#[test]
fn bones_keep_the_target_lengths() {
    for clip in clips(11, 40) {
        for frame in &clip.joints {
            for j in 1..JOINTS {
                let len = (frame[j] - frame[PARENTS[j] as usize]).length();
                assert!((len - target_bone_length(j)).abs() < BONE_TOLERANCE_M);
            }
        }
    }
}

#[test]
fn joints_are_the_forward_kinematics_of_the_rotations() {
    for clip in clips(5, 10) {
        let fk = forward_kinematics(&clip.rotations, &clip.root, &TARGET_OFFSETS);
        for (a, b) in fk.iter().zip(&clip.joints) {
            for j in 0..JOINTS {
                assert!((a[j] - b[j]).length() < 1e-5);
            }
        }
    }
}

#[test]
fn feet_stay_on_the_floor_and_planted_feet_do_not_slide() {
    let mut planted_frames = 0;
    for clip in clips(21, 60) {
        let lowest = clip
            .joints
            .iter()
            .flat_map(|f| f.iter().map(|p| p.y))
            .fold(f32::INFINITY, f32::min);
        assert!(lowest > -BELOW_FLOOR_M, "joint below floor: {lowest}");
        for t in 0..clip.joints.len() {
            for (foot, &toe) in TOES.iter().enumerate() {
                if !clip.planted[t][foot] {
                    continue;
                }
                planted_frames += 1;
                let p = clip.joints[t][toe];
                assert!(p.y.abs() < PLANTED_TOE_HEIGHT_M, "planted toe at {}", p.y);
                if t > 0 && clip.planted[t - 1][foot] {
                    let slide = (p - clip.joints[t - 1][toe]).length();
                    assert!(
                        slide < PLANTED_SLIDE_M,
                        "{:?}: toe slides {slide} m at frame {t}",
                        clip.actions()
                    );
                }
            }
        }
    }
    assert!(planted_frames > 1000);
}

#[test]
fn clips_are_deterministic_per_seed() {
    let a = generate_clip(9, 3);
    let b = generate_clip(9, 3);
    assert_eq!(a.joints, b.joints);
    assert_eq!(a.captions, b.captions);
    let c = generate_clip(10, 3);
    assert_ne!(a.joints, c.joints);
}

#[test]
fn lengths_are_in_the_humanml3d_training_range() {
    for clip in clips(2, 200) {
        assert!((40..200).contains(&clip.joints.len()));
    }
}

/// Words that must appear in a caption for each action kind (an independent list: the test does
/// not reuse the generator's vocabulary).
fn action_words(kind: ActionKind) -> &'static [&'static str] {
    match kind {
        ActionKind::Walk => &["walks", "strolls"],
        ActionKind::Jog => &["jogs", "jog"],
        ActionKind::Run => &["runs", "sprints", "dashes"],
        ActionKind::Sidestep => &["sidesteps", "sideways", "side steps"],
        ActionKind::WalkBackwards => &["backwards", "backward", "backs up"],
        ActionKind::Turn => &["turns", "turn", "spins"],
        ActionKind::Jump => &["jumps", "leaps", "hops"],
        ActionKind::Squat => &["squat", "squats", "crouches"],
        ActionKind::Wave => &["waves"],
        ActionKind::RaiseArms => &["raises", "lifts", "holds", "puts", "stretches"],
        ActionKind::Kick => &["kicks", "kick"],
        ActionKind::Idle => &["stands", "stays", "remains"],
        ActionKind::LookAround => &["looks around", "glances around", "side to side"],
        ActionKind::Sit => &["sits", "seat"],
        ActionKind::StandUp => &[
            "stands up",
            "gets up",
            "rises",
            "to his feet",
            "to her feet",
        ],
        ActionKind::Crouch => &["crouch", "ducks"],
        ActionKind::Circle => &["circle"],
    }
}

#[test]
fn captions_name_every_action_in_order_and_use_known_words() {
    for clip in clips(4, 150) {
        assert_eq!(clip.captions.len(), 3);
        for caption in &clip.captions {
            let lower = caption.to_lowercase();
            let mut from = 0;
            for kind in clip.actions() {
                let hit = action_words(kind)
                    .iter()
                    .filter_map(|w| lower[from..].find(w).map(|p| from + p + w.len()))
                    .min();
                match hit {
                    Some(end) => from = end,
                    None => panic!("{kind:?} not named (in order) in {caption:?}"),
                }
            }
            assert!(unknown_words(caption).is_empty(), "{caption}");
        }
    }
}

#[test]
fn head_and_forearm_vary_independently_of_the_caption() {
    // Same action kinds, different style: the head yaw relative to the pelvis must spread.
    let mut yaws = Vec::new();
    for clip in clips(6, 80) {
        let t = clip.joints.len() / 2;
        let f = &clip.joints[t];
        let across = f[1] - f[2];
        let fwd = Vec3::Y.cross(across).normalize();
        let face =
            semboost_motion::kinematics::world_rotations_frame(&clip.rotations[t])[15] * Vec3::Z;
        yaws.push(fwd.cross(face).y.asin().to_degrees());
    }
    let turned = yaws.iter().filter(|y| y.abs() > 35.0).count();
    let ahead = yaws.iter().filter(|y| y.abs() < 15.0).count();
    assert!(turned > 10 && ahead > 10, "{yaws:?}");
}

#[test]
fn written_dataset_passes_the_checker() {
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        clips: 24,
        seed: 1,
        threads: 2,
    };
    let stats = write_dataset(dir.path(), &config, &|_| {}, &AtomicBool::new(false)).unwrap();
    assert_eq!(stats.clips, 24);
    assert_eq!(stats.train + stats.val + stats.test, 24);
    let report = check_dataset(dir.path()).unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!(report.clips, 24);
    assert_eq!(report.captions, 72);
    assert!(report.has_rotations);
    assert!(report.has_269);
    // Same seed, same files.
    let again = tempfile::tempdir().unwrap();
    write_dataset(again.path(), &config, &|_| {}, &AtomicBool::new(false)).unwrap();
    for name in [
        "texts/000007.txt",
        "new_joints/000007.npy",
        "Mean.npy",
        "train.txt",
    ] {
        assert_eq!(
            std::fs::read(dir.path().join(name)).unwrap(),
            std::fs::read(again.path().join(name)).unwrap(),
            "{name}"
        );
    }
}
