//! Whole captions: the sentence grammar, rotation augmentation, short clips and bad input.

mod enhance_support;

use enhance_support::*;
use glam::{Quat, Vec3};
use semboost_enhance::{
    classify_trajectory, describe, enhance_caption, Compass, EnhanceConfig, EnhanceError,
    EnhanceWarning, Part, TrajectoryStatus,
};
use semboost_motion::augment::{rotate_joints, rotate_rotations, QuarterTurn};
use semboost_motion::skeleton::JOINTS;

#[test]
fn full_caption_follows_the_grammar() {
    let clip = Clip::walking(100, Vec3::NEG_Z).with_joint(NECK, |_| neck_pitch_down(45.0));
    let (caption, description) = enhance_caption(
        "A person walks.",
        &clip.joints(),
        Some(&clip.local),
        &EnhanceConfig::default(),
    )
    .unwrap();
    assert_eq!(
        caption,
        "A person walks. During the process, the person moves to the south, the person keeps \
         looking forward downward all the time, his left forearm keeps at body's beside all the time."
    );
    assert!(description.warnings.is_empty());
}

#[test]
fn only_requested_parts_appear() {
    let clip = Clip::walking(40, Vec3::Z);
    let config = EnhanceConfig {
        parts: vec![Part::Trajectory],
        ..EnhanceConfig::default()
    };
    let (caption, _) = enhance_caption("a man walks", &clip.joints(), None, &config).unwrap();
    assert_eq!(
        caption,
        "a man walks. During the process, the person moves to the north."
    );
    let none = EnhanceConfig {
        parts: vec![],
        ..EnhanceConfig::default()
    };
    let (caption, _) = enhance_caption("a man walks", &clip.joints(), None, &none).unwrap();
    assert_eq!(caption, "a man walks");
}

#[test]
fn positions_only_head_is_reported() {
    let clip = Clip::walking(40, Vec3::Z);
    let d = describe(&clip.joints(), None, &EnhanceConfig::default()).unwrap();
    assert!(d.warnings.contains(&EnhanceWarning::HeadFromPositions));
}

#[test]
fn ninety_degree_augmentation_renames_the_compass_words() {
    // +90° about +Y (right-handed) takes north (+Z) to west (+X); each further quarter turn
    // moves the word two 45° sectors on, counter-clockwise seen from above.
    let clip = Clip::walking(60, Vec3::Z);
    let joints = clip.joints();
    let expected = [
        (QuarterTurn::Deg90, "west"),
        (QuarterTurn::Deg180, "south"),
        (QuarterTurn::Deg270, "east"),
    ];
    for (degrees, word) in expected {
        let turned = rotate_joints(&joints, degrees);
        let turned_rots = rotate_rotations(&clip.local, degrees);
        let degrees = degrees.degrees();
        let d = describe(&turned, Some(&turned_rots), &EnhanceConfig::default()).unwrap();
        assert_eq!(
            d.part(Part::Trajectory).unwrap().clause,
            format!("the person moves to the {word}"),
            "{degrees}°"
        );
        // Body-relative parts do not change under a turn of the whole clip.
        let original = describe(&joints, Some(&clip.local), &EnhanceConfig::default()).unwrap();
        assert_eq!(d.part(Part::Head), original.part(Part::Head));
        assert_eq!(d.part(Part::LeftForearm), original.part(Part::LeftForearm));
    }
    let diagonal = rotate_joints(
        &Clip::walking(60, Compass::NorthEast.direction()).joints(),
        QuarterTurn::Deg90,
    );
    let statuses = classify_trajectory(&diagonal).unwrap();
    assert!(statuses
        .iter()
        .all(|s| *s == TrajectoryStatus::Moves(Compass::NorthWest)));
}

#[test]
fn too_short_clip_leaves_the_caption_unchanged_with_a_warning() {
    let clip = Clip::walking(7, Vec3::Z);
    let (caption, d) = enhance_caption(
        "A person walks.",
        &clip.joints(),
        Some(&clip.local),
        &EnhanceConfig::default(),
    )
    .unwrap();
    assert_eq!(caption, "A person walks.");
    assert!(d.parts.is_empty());
    assert_eq!(
        d.warnings,
        vec![EnhanceWarning::ClipTooShort {
            frames: 7,
            step: 10
        }]
    );
    // One frame is still a (short) clip, not a crash.
    let one = Clip::standing(1);
    assert!(describe(&one.joints(), None, &EnhanceConfig::default()).is_ok());
}

#[test]
fn step_is_configurable() {
    let clip = Clip::walking(7, Vec3::Z);
    let config = EnhanceConfig {
        step: 2,
        min_run_frames: 1,
        ..EnhanceConfig::default()
    };
    let d = describe(&clip.joints(), None, &config).unwrap();
    assert_eq!(d.part(Part::Trajectory).unwrap().samples.len(), 3);
}

#[test]
fn bad_input_is_a_clear_error() {
    let config = EnhanceConfig::default();
    assert_eq!(describe(&[], None, &config), Err(EnhanceError::Empty));
    let mut joints = Clip::walking(20, Vec3::Z).joints();
    joints[4][7].x = f32::INFINITY;
    assert_eq!(
        describe(&joints, None, &config),
        Err(EnhanceError::NonFiniteJoint { frame: 4, joint: 7 })
    );
    let clip = Clip::walking(20, Vec3::Z);
    let short_rots = vec![[Quat::IDENTITY; JOINTS]; 19];
    assert_eq!(
        describe(&clip.joints(), Some(&short_rots), &config),
        Err(EnhanceError::RotationFrameMismatch {
            joints: 20,
            rotations: 19
        })
    );
    let mut nan_rots = clip.local.clone();
    nan_rots[3][15] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
    assert_eq!(
        describe(&clip.joints(), Some(&nan_rots), &config),
        Err(EnhanceError::BadRotation {
            frame: 3,
            joint: 15
        })
    );
    let zero_step = EnhanceConfig {
        step: 0,
        ..EnhanceConfig::default()
    };
    assert!(matches!(
        describe(&clip.joints(), None, &zero_step),
        Err(EnhanceError::Config(_))
    ));
    let error = describe(&joints, None, &config).unwrap_err().to_string();
    assert!(
        error.contains("frame 4") && error.contains("joint 7"),
        "{error}"
    );
}

#[test]
fn description_serialises_for_json_output() {
    let clip = Clip::walking(40, Vec3::Z);
    let d = describe(&clip.joints(), Some(&clip.local), &EnhanceConfig::default()).unwrap();
    let json = serde_json::to_value(&d).unwrap();
    assert_eq!(json["parts"][0]["part"], "trajectory");
    assert_eq!(json["parts"][0]["sequence"][0], "north");
}
