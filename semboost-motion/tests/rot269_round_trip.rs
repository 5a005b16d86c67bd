//! 269 round trip: joints + rotations → 269 → joints matches the source within 1e-4 (also after
//! rotation augmentation), and the recovered clip travels in the source's world direction.

mod common;

use common::motion::{walk, Walk};
use glam::Vec3;
use semboost_motion::augment::{rotate_clip, rotate_features_269, QuarterTurn};
use semboost_motion::features::{
    features_269, recover_from_269, recover_rotations_269, FEATURE_DIM_269,
};
use semboost_motion::skeleton::JOINTS;

/// Acceptance tolerance of the issue (metres).
const ROUND_TRIP_TOL: f32 = 1e-4;
/// Cosine between source and recovered travel directions that counts as "the same direction".
const SAME_DIRECTION_COS: f32 = 0.9999;

fn max_diff(a: &[[Vec3; JOINTS]], b: &[[Vec3; JOINTS]]) -> f32 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

fn travel(clip: &[[Vec3; JOINTS]]) -> Vec3 {
    let d = clip[clip.len() - 1][0] - clip[0][0];
    Vec3::new(d.x, 0.0, d.z).normalize()
}

fn check_round_trip(joints: &[[Vec3; JOINTS]], rotations: &[[glam::Quat; JOINTS]], label: &str) {
    let f = features_269(joints, rotations).unwrap();
    assert_eq!(f.dim, FEATURE_DIM_269);
    assert_eq!(f.frames(), joints.len() - 1);
    let recovered = recover_from_269(&f).unwrap();
    let source = &joints[..joints.len() - 1];
    let d = max_diff(&recovered, source);
    eprintln!("{label}: max diff {d:e}");
    assert!(d <= ROUND_TRIP_TOL, "{label}: max |diff| {d:e}");
    let cos = travel(&recovered).dot(travel(source));
    assert!(
        cos >= SAME_DIRECTION_COS,
        "{label}: travel direction cos {cos}"
    );
    // The rotation block gives the rotations back.
    let rots = recover_rotations_269(&f).unwrap();
    for (a, b) in rots.iter().flatten().zip(rotations.iter().flatten()) {
        assert!(a.dot(*b).abs() > 1.0 - 1e-5, "{label}: rotation changed");
    }
}

#[test]
fn round_trip_in_every_quarter_turn() {
    let (joints, rotations) = walk(&Walk::default());
    for turn in QuarterTurn::ALL {
        let (j, r) = rotate_clip(&joints, &rotations, turn);
        check_round_trip(&j, &r, &format!("{}°", turn.degrees()));
    }
}

#[test]
fn round_trip_with_other_headings_and_twists() {
    for (heading, twist, turn_rate) in [(-2.5, -0.3, -0.02), (3.0, 0.0, 0.0), (1.4, 0.4, 0.03)] {
        let (j, r) = walk(&Walk {
            heading,
            twist,
            turn_rate,
            frames: 31,
            ..Walk::default()
        });
        check_round_trip(&j, &r, &format!("heading {heading}"));
    }
}

#[test]
fn rotation_changes_only_the_root_slot_and_heading() {
    let (joints, rotations) = walk(&Walk::default());
    let base = features_269(&joints, &rotations).unwrap();
    let (j, r) = rotate_clip(&joints, &rotations, QuarterTurn::Deg90);
    let turned = features_269(&j, &r).unwrap();
    // Everything but the root slot of the rotation block is rotation invariant.
    for t in 0..base.frames() {
        for k in (0..FEATURE_DIM_269).filter(|k| !(67..73).contains(k)) {
            assert!(
                (base.row(t)[k] - turned.row(t)[k]).abs() < 1e-4,
                "row {t} dim {k}"
            );
        }
    }
    let a = recover_from_269(&base).unwrap();
    let b = recover_from_269(&turned).unwrap();
    let expected = QuarterTurn::Deg90.rotate(travel(&a));
    assert!(travel(&b).dot(expected) > SAME_DIRECTION_COS);
}

#[test]
fn turning_269_features_equals_features_of_the_turned_clip() {
    let (joints, rotations) = walk(&Walk::default());
    let base = features_269(&joints, &rotations).unwrap();
    for turn in QuarterTurn::ALL {
        let (j, r) = rotate_clip(&joints, &rotations, turn);
        let expected = features_269(&j, &r).unwrap();
        let got = rotate_features_269(&base, turn).unwrap();
        let d = got
            .data
            .iter()
            .zip(&expected.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(d < 1e-4, "{}°: max |diff| {d:e}", turn.degrees());
    }
}
