//! Each part's extractor + translator + combiner on constructed motions (issue #3 acceptance).

mod enhance_support;

use enhance_support::*;
use glam::Vec3;
use semboost_enhance::{
    classify_head, classify_left_forearm, describe, ArmStatus, Compass, Description, EnhanceConfig,
    HeadPitch, HeadYaw, Part, Status,
};

fn describe_all(clip: &Clip, with_rotations: bool) -> Description {
    let config = EnhanceConfig {
        parts: Part::ALL.to_vec(),
        ..EnhanceConfig::default()
    };
    let rotations = with_rotations.then_some(clip.local.as_slice());
    describe(&clip.joints(), rotations, &config).expect("constructed clips are valid")
}

fn clause(description: &Description, part: Part) -> String {
    description
        .part(part)
        .expect("part described")
        .clause
        .clone()
}

#[test]
fn walking_toward_each_compass_direction() {
    for compass in Compass::ALL {
        let clip = Clip::walking(60, compass.direction());
        let d = describe_all(&clip, true);
        assert_eq!(
            clause(&d, Part::Trajectory),
            format!("the person moves to the {}", compass.word()),
            "walking toward {compass:?}"
        );
        assert_eq!(
            d.part(Part::Trajectory).unwrap().sequence,
            vec![compass.word()]
        );
    }
}

#[test]
fn facing_follows_the_walk() {
    let cases = [
        (Compass::North, "north"),
        (Compass::West, "west"),
        (Compass::South, "south"),
        (Compass::East, "east"),
    ];
    for (compass, word) in cases {
        let d = describe_all(&Clip::walking(40, compass.direction()), false);
        assert_eq!(
            clause(&d, Part::BodyDirection),
            format!("the person keeps facing the {word} all the time")
        );
    }
}

#[test]
fn walking_out_and_back() {
    let clip = Clip::walking(120, Vec3::Z).then_walk(60, Vec3::NEG_Z);
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::Trajectory),
        "the person moves to the north, then the south, finally back to the middle"
    );
}

#[test]
fn walking_away_does_not_come_back() {
    let clip = Clip::walking(120, Vec3::Z).then_walk(60, Vec3::NEG_X);
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::Trajectory),
        "the person moves to the north, then the east"
    );
}

#[test]
fn standing_still() {
    let d = describe_all(&Clip::standing(60), true);
    assert_eq!(
        clause(&d, Part::Trajectory),
        "the person stays in place all the time"
    );
    assert_eq!(
        clause(&d, Part::Head),
        "the person keeps looking forward all the time"
    );
    assert_eq!(
        clause(&d, Part::LeftForearm),
        "his left forearm keeps at body's beside all the time"
    );
    assert_eq!(
        clause(&d, Part::RightHand),
        "his right hand keeps at body's beside all the time"
    );
}

#[test]
fn walk_then_stop() {
    let mut clip = Clip::walking(80, Vec3::X);
    let stop = clip.root[39];
    clip.root[40..].iter_mut().for_each(|r| *r = stop);
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::Trajectory),
        "the person moves to the west, then stays in place"
    );
}

#[test]
fn head_turned_while_walking_with_rotations_and_positions_only() {
    let cases = [
        (neck_yaw(60.0), "leftward"),
        (neck_yaw(-60.0), "rightward"),
        (neck_pitch_down(45.0), "forward downward"),
    ];
    for (turn, word) in cases {
        for heading in [Vec3::Z, Vec3::new(-1.0, 0.0, -1.0)] {
            let clip = Clip::walking(60, heading).with_joint(NECK, |_| turn);
            for with_rotations in [true, false] {
                let d = describe_all(&clip, with_rotations);
                assert_eq!(
                    clause(&d, Part::Head),
                    format!("the person keeps looking {word} all the time"),
                    "turn {turn:?}, heading {heading}, rotations {with_rotations}"
                );
            }
        }
    }
}

#[test]
fn head_joint_rotation_is_seen_only_with_rotations() {
    // The documented limitation: the head joint's own rotation moves no position.
    let clip = Clip::walking(40, Vec3::Z).with_joint(HEAD, |_| neck_yaw(60.0));
    let joints = clip.joints();
    let with = classify_head(&joints, Some(&clip.local)).unwrap();
    let without = classify_head(&joints, None).unwrap();
    assert!(with
        .iter()
        .all(|s| s.yaw == HeadYaw::Leftward && s.pitch == HeadPitch::Level));
    assert!(without.iter().all(|s| s.yaw == HeadYaw::Forward));
}

#[test]
fn head_turns_in_sequence() {
    let clip = Clip::walking(80, Vec3::Z)
        .with_joint_in(NECK, 0..40, |_| neck_pitch_down(40.0))
        .with_joint_in(NECK, 40..80, |_| neck_yaw(140.0));
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::Head),
        "the person looks forward downward, then leftward backward"
    );
}

#[test]
fn left_forearm_forward_up_versus_hanging() {
    let up = Clip::standing(40).with_joint(LEFT_SHOULDER, |_| left_shoulder_flexion(135.0));
    let d = describe_all(&up, true);
    assert_eq!(
        clause(&d, Part::LeftForearm),
        "his left forearm keeps at left front up all the time"
    );
    let raised = Clip::standing(40).with_joint(LEFT_SHOULDER, |_| left_shoulder_flexion(180.0));
    let statuses = classify_left_forearm(&raised.joints()).unwrap();
    assert!(
        statuses.iter().all(|s| *s == ArmStatus::RaiseUp),
        "{statuses:?}"
    );
    let hanging = describe_all(&Clip::standing(40), true);
    assert_eq!(
        clause(&hanging, Part::LeftForearm),
        "his left forearm keeps at body's beside all the time"
    );
}

/// Left arm swinging ±40° with a 2 s period, as in a slow walk.
fn swing(t: usize) -> glam::Quat {
    let phase = std::f32::consts::TAU * t as f32 / 40.0;
    left_shoulder_flexion(40.0 * phase.sin())
}

#[test]
fn alternating_arm_swing_repeats() {
    let clip = Clip::walking(200, Vec3::Z).with_joint(LEFT_SHOULDER, swing);
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::LeftForearm),
        "his left forearm moves to left front, left back repeatly"
    );
}

#[test]
fn the_authors_forearm_example() {
    let clip =
        Clip::walking(200, Vec3::NEG_Z).with_joint_in(LEFT_SHOULDER, 60..200, |t| swing(t - 60));
    let d = describe_all(&clip, true);
    assert_eq!(
        clause(&d, Part::Trajectory),
        "the person moves to the south"
    );
    assert_eq!(
        clause(&d, Part::LeftForearm),
        "his left forearm moves to body's beside, then left front, left back repeatly"
    );
}

#[test]
fn classifiers_are_deterministic_and_per_frame() {
    let clip = Clip::walking(57, Vec3::X).with_joint(LEFT_SHOULDER, swing);
    let joints = clip.joints();
    let a = classify_left_forearm(&joints).unwrap();
    let b = classify_left_forearm(&joints).unwrap();
    assert_eq!(a.len(), joints.len());
    assert_eq!(a, b);
    assert!(a
        .iter()
        .all(|s| ArmStatus::from_index(s.index()) == Some(*s)));
}
