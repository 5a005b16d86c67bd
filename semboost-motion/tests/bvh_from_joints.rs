//! BVH export from joint positions (issue #17): export → write → semboost's BVH reader lands
//! every joint where it was, within 1 mm, for motions with constant bone lengths and rigid
//! girdles (a turn through 180°, a random smooth motion with arms overhead, synthetic clips),
//! states the residual where one rotation per joint cannot follow the motion (the reference's
//! noisy golden cases, a generated motion), and never flips a rotation between frames.

mod common;

use glam::{EulerRot, Quat, Vec3};
use rand::{Rng, SeedableRng};
use semboost_motion::bvh::{
    bvh_from_joints_with, import_bvh, parse_bvh, rotations_from_joints, write_bvh, ExportUnits,
    Girdles, ImportOptions,
};
use semboost_motion::io::motion_npy;
use semboost_motion::kinematics::forward_kinematics;
use semboost_motion::skeleton::{joint, JOINTS, TARGET_OFFSETS};

/// The tolerance for motions the skeleton can follow (m).
const EXACT_M: f32 = 1e-3;
/// Largest joint error measured on the reference's two golden cases (21.7 and 9.0 mm: their
/// per-joint noise bends the girdles by up to 17° between frames), with a margin; docs/bvh.md.
const GOLDEN_RESIDUAL_M: f32 = 0.025;
/// Largest joint error measured on `testdata/bvh/generated_walk.npy` (docs/bvh.md), with a margin.
const GENERATED_RESIDUAL_M: f32 = 0.12;
/// The same with per-bone girdles (what the bone-length changes alone force), with a margin.
const GENERATED_PER_BONE_RESIDUAL_M: f32 = 0.12;

/// Export (22 joints) → BVH text → parse → import: the joints semboost's reader gets back.
fn round_trip(joints: &[[Vec3; JOINTS]], units: ExportUnits) -> Vec<[Vec3; JOINTS]> {
    round_trip_with(joints, units, Girdles::Rigid)
}

fn round_trip_with(
    joints: &[[Vec3; JOINTS]],
    units: ExportUnits,
    girdles: Girdles,
) -> Vec<[Vec3; JOINTS]> {
    let bvh = bvh_from_joints_with(joints, 20.0, units, girdles);
    let mut text = Vec::new();
    write_bvh(&mut text, &bvh).unwrap();
    let parsed = parse_bvh(&String::from_utf8(text).unwrap()).unwrap();
    import_bvh(&parsed, &ImportOptions::default())
        .unwrap()
        .joints
}

/// Largest joint error (m) and where (frame, joint).
fn max_error(a: &[[Vec3; JOINTS]], b: &[[Vec3; JOINTS]]) -> (f32, usize, usize) {
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0, 0, 0);
    for (t, (x, y)) in a.iter().zip(b).enumerate() {
        for j in 0..JOINTS {
            let e = (x[j] - y[j]).length();
            if e > worst.0 {
                worst = (e, t, j);
            }
        }
    }
    worst
}

/// Fitted rotations: consecutive frames in one hemisphere, and no jump bigger than `max_deg`.
fn assert_no_flips(joints: &[[Vec3; JOINTS]], max_deg: f32) {
    let (rotations, _) = rotations_from_joints(joints);
    for t in 1..rotations.len() {
        for (j, (q, prev)) in rotations[t].iter().zip(&rotations[t - 1]).enumerate() {
            let dot = q.dot(*prev);
            assert!(dot >= 0.0, "frame {t} joint {j}: dot {dot}");
            let step = 2.0 * dot.min(1.0).acos().to_degrees();
            assert!(step < max_deg, "frame {t} joint {j}: {step}° in one frame");
        }
    }
}

/// A rig with SMPL-like girdles: hips below and behind the pelvis, collars above spine3 (the
/// T2M right angles are the exception, not the rule).
fn smpl_like_offsets() -> [[f32; 3]; JOINTS] {
    let mut o = TARGET_OFFSETS;
    o[joint::LEFT_HIP] = [0.058, -0.082, -0.017];
    o[joint::RIGHT_HIP] = [-0.061, -0.089, -0.014];
    o[joint::SPINE1] = [0.003, 0.11, -0.026];
    o[joint::NECK] = [-0.002, 0.21, -0.034];
    o[joint::LEFT_COLLAR] = [0.081, 0.119, -0.02];
    o[joint::RIGHT_COLLAR] = [-0.079, 0.115, -0.019];
    o
}

/// A walk-in-place that turns through 200° about the vertical.
fn turn_through_180(offsets: &[[f32; 3]; JOINTS]) -> Vec<[Vec3; JOINTS]> {
    let frames = 80;
    let mut rots = Vec::with_capacity(frames);
    let mut root = Vec::with_capacity(frames);
    for t in 0..frames {
        let phase = 0.35 * t as f32;
        let mut local = [Quat::IDENTITY; JOINTS];
        local[0] = Quat::from_euler(
            EulerRot::YXZ,
            (200.0f32 * t as f32 / (frames - 1) as f32).to_radians(),
            0.05 * phase.sin(),
            0.0,
        );
        local[joint::LEFT_HIP] = Quat::from_rotation_x(0.5 * phase.sin());
        local[joint::RIGHT_HIP] = Quat::from_rotation_x(-0.5 * phase.sin());
        local[joint::LEFT_KNEE] = Quat::from_rotation_x(0.4 * (1.0 + phase.cos()));
        local[joint::RIGHT_KNEE] = Quat::from_rotation_x(0.4 * (1.0 - phase.cos()));
        local[joint::SPINE2] = Quat::from_rotation_y(0.2 * phase.sin());
        local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(1.2);
        local[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(-1.2);
        local[joint::LEFT_ELBOW] = Quat::from_rotation_y(0.6);
        rots.push(local);
        root.push(Vec3::new(0.3, 0.93 + 0.02 * phase.sin(), -0.2));
    }
    forward_kinematics(&rots, &root, offsets)
}

/// Every joint turning by a sum of random slow sines (up to ~100°: arms go overhead, through
/// the direction opposite to their rest direction), root wandering and spinning.
fn random_smooth(seed: u64, offsets: &[[f32; 3]; JOINTS]) -> Vec<[Vec3; JOINTS]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let frames = 120;
    let waves: Vec<[(f32, f32, f32); 3]> = (0..JOINTS)
        .map(|_| {
            std::array::from_fn(|_| {
                (
                    rng.random_range(0.2..1.8),
                    rng.random_range(0.02..0.12),
                    rng.random_range(0.0..6.3),
                )
            })
        })
        .collect();
    let rots: Vec<[Quat; JOINTS]> = (0..frames)
        .map(|t| {
            std::array::from_fn(|j| {
                let [a, b, c] =
                    waves[j].map(|(amp, freq, phase)| amp * (freq * t as f32 + phase).sin());
                Quat::from_euler(EulerRot::ZXY, a, b, c)
            })
        })
        .collect();
    let root: Vec<Vec3> = (0..frames)
        .map(|t| Vec3::new(0.01 * t as f32, 0.9 + 0.1 * (0.05 * t as f32).sin(), 0.0))
        .collect();
    forward_kinematics(&rots, &root, offsets)
}

#[test]
fn a_turn_through_180_degrees_is_reproduced() {
    for offsets in [TARGET_OFFSETS, smpl_like_offsets()] {
        let joints = turn_through_180(&offsets);
        for units in [ExportUnits::Centimetres, ExportUnits::Metres] {
            let (e, t, j) = max_error(&round_trip(&joints, units), &joints);
            eprintln!(
                "turn through 180°: {:.4} mm (frame {t}, joint {j})",
                e * 1e3
            );
            assert!(e < EXACT_M, "{e} m at frame {t}, joint {j}");
        }
        assert_no_flips(&joints, 30.0);
    }
}

#[test]
fn random_smooth_motions_are_reproduced() {
    for seed in 0..4 {
        let joints = random_smooth(seed, &smpl_like_offsets());
        let (e, t, j) = max_error(&round_trip(&joints, ExportUnits::Centimetres), &joints);
        eprintln!(
            "random smooth {seed}: {:.4} mm (frame {t}, joint {j})",
            e * 1e3
        );
        assert!(e < EXACT_M, "seed {seed}: {e} m at frame {t}, joint {j}");
        assert_no_flips(&joints, 45.0);
    }
}

#[test]
fn synthetic_clips_are_reproduced() {
    for i in 0..3 {
        let clip = semboost_synth::generate_clip(21, i);
        let (e, t, j) = max_error(
            &round_trip(&clip.joints, ExportUnits::Centimetres),
            &clip.joints,
        );
        assert!(e < EXACT_M, "clip {i}: {e} m at frame {t}, joint {j}");
        assert_no_flips(&clip.joints, 45.0);
    }
}

fn golden_positions() -> Vec<(String, Vec<[Vec3; JOINTS]>)> {
    let file = common::load("features_from_joints.json");
    common::cases(&file)
        .iter()
        .map(|case| {
            let flat: Vec<f32> = common::flat(&case["expected"]["uniform_skeleton_positions"])
                .into_iter()
                .map(|v| v as f32)
                .collect();
            (
                case["name"].as_str().unwrap().to_string(),
                motion_npy::joints_from_flat(&flat),
            )
        })
        .collect()
}

#[test]
fn golden_target_skeleton_positions_keep_their_stated_residual() {
    // Bone lengths are the target skeleton's to 1e-7, but the reference's synthetic inputs add
    // noise to every joint, which the HumanML3D retargeting keeps in each bone's direction: the
    // hips and spine1 move against the pelvis (and neck and collars against spine3) by up to
    // 17°. One rotation per joint cannot follow that; the fit spreads it least-squares and keeps
    // it from running down the limbs.
    for (name, joints) in golden_positions() {
        let (e, t, j) = max_error(&round_trip(&joints, ExportUnits::Centimetres), &joints);
        eprintln!("golden {name}: {:.2} mm (frame {t}, joint {j})", e * 1e3);
        assert!(
            e < GOLDEN_RESIDUAL_M,
            "{name}: {e} m at frame {t}, joint {j}"
        );
        assert_no_flips(&joints, 45.0);
    }
}

#[test]
fn golden_target_skeleton_positions_are_reproduced_with_per_bone_girdles() {
    for (name, joints) in golden_positions() {
        let back = round_trip_with(&joints, ExportUnits::Centimetres, Girdles::PerBone);
        let (e, t, j) = max_error(&back, &joints);
        eprintln!(
            "golden {name}, per-bone girdles: {:.4} mm (frame {t}, joint {j})",
            e * 1e3
        );
        assert!(e < EXACT_M, "{name}: {e} m at frame {t}, joint {j}");
    }
}

#[test]
fn golden_positions_with_their_girdles_made_rigid_are_reproduced() {
    // The same motions with each frame's girdles replaced by the clip's mean girdle shape (legs,
    // spine, arms and head as they were): now one rotation per joint can follow them exactly.
    for (name, joints) in golden_positions() {
        let (rotations, offsets) = rotations_from_joints(&joints);
        let root: Vec<Vec3> = joints.iter().map(|f| f[0]).collect();
        let rigid = forward_kinematics(&rotations, &root, &offsets);
        let (e, t, j) = max_error(&round_trip(&rigid, ExportUnits::Centimetres), &rigid);
        eprintln!(
            "golden {name}, rigid girdles: {:.4} mm (frame {t}, joint {j})",
            e * 1e3
        );
        assert!(e < EXACT_M, "{name}: {e} m at frame {t}, joint {j}");
    }
}

#[test]
fn a_generated_motion_keeps_its_stated_residual() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../testdata/bvh/generated_walk.npy"
    );
    let joints = motion_npy::read_joints(std::path::Path::new(path)).unwrap();
    let (e, t, j) = max_error(&round_trip(&joints, ExportUnits::Centimetres), &joints);
    eprintln!("generated walk: {:.2} mm (frame {t}, joint {j})", e * 1e3);
    assert!(e < GENERATED_RESIDUAL_M, "{e} m at frame {t}, joint {j}");
    // The generated bones themselves turn by up to 62° between frames.
    assert_no_flips(&joints, 90.0);
    let back = round_trip_with(&joints, ExportUnits::Centimetres, Girdles::PerBone);
    let (e, t, j) = max_error(&back, &joints);
    eprintln!(
        "generated walk, per-bone girdles: {:.2} mm (frame {t}, joint {j})",
        e * 1e3
    );
    assert!(
        e < GENERATED_PER_BONE_RESIDUAL_M,
        "{e} m at frame {t}, joint {j}"
    );
}
