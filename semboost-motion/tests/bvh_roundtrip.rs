//! BVH export/import (issue #4): synthetic clips survive export → parse → import within 1 mm,
//! an independent parser (`bvh_anim`) reads our files, rigs with other names/units/rates import,
//! and malformed files give line-numbered errors instead of panics.

use glam::Vec3;
use semboost_motion::bvh::{
    bvh_from_joints, bvh_from_rotations, import_bvh, parse_bvh, write_bvh, BvhProblem, ExportUnits,
    ImportOptions, NameMap,
};
use semboost_motion::kinematics::world_rotations_frame;
use semboost_motion::skeleton::{JOINTS, TARGET_OFFSETS};
use semboost_synth::generate_clip;

/// The round-trip tolerance (m).
const ROUND_TRIP_M: f32 = 1e-3;

fn to_text(bvh: &semboost_motion::bvh::Bvh) -> String {
    let mut out = Vec::new();
    write_bvh(&mut out, bvh).unwrap();
    String::from_utf8(out).unwrap()
}

fn max_error(a: &[[Vec3; JOINTS]], b: &[[Vec3; JOINTS]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..JOINTS).map(move |j| (x[j] - y[j]).length()))
        .fold(0.0, f32::max)
}

fn synthetic_bvh(seed: u64, index: u64, units: ExportUnits) -> (String, Vec<[Vec3; JOINTS]>) {
    let clip = generate_clip(seed, index);
    let bvh = bvh_from_rotations(&clip.rotations, &clip.root, &TARGET_OFFSETS, 20.0, units);
    (to_text(&bvh), clip.joints)
}

#[test]
fn export_from_rotations_reimports_within_a_millimetre() {
    for i in 0..6 {
        let clip = generate_clip(8, i);
        let bvh = bvh_from_rotations(
            &clip.rotations,
            &clip.root,
            &TARGET_OFFSETS,
            20.0,
            ExportUnits::Centimetres,
        );
        let parsed = parse_bvh(&to_text(&bvh)).unwrap();
        let imported = import_bvh(&parsed, &ImportOptions::default()).unwrap();
        assert!((imported.scale - 0.01).abs() < 1e-9, "cm detected");
        assert!(max_error(&imported.joints, &clip.joints) < ROUND_TRIP_M);
        // Rotations come back too (world orientations, so the head's facing survives).
        for (a, b) in imported.rotations.iter().zip(&clip.rotations) {
            let (wa, wb) = (world_rotations_frame(a), world_rotations_frame(b));
            for j in 0..JOINTS {
                assert!(wa[j].dot(wb[j]).abs() > 0.9999, "joint {j}");
            }
        }
    }
}

#[test]
fn export_from_joints_reimports_within_a_millimetre() {
    for i in 0..4 {
        let clip = generate_clip(12, i);
        for units in [ExportUnits::Centimetres, ExportUnits::Metres] {
            let bvh = bvh_from_joints(&clip.joints, 20.0, units);
            let parsed = parse_bvh(&to_text(&bvh)).unwrap();
            let imported = import_bvh(&parsed, &ImportOptions::default()).unwrap();
            assert!(max_error(&imported.joints, &clip.joints) < ROUND_TRIP_M);
        }
    }
}

#[test]
fn independent_parser_reads_our_files() {
    let (text, joints) = synthetic_bvh(2, 5, ExportUnits::Centimetres);
    let bvh = bvh_anim::from_bytes(text.as_bytes()).expect("bvh_anim parses our file");
    assert_eq!(bvh.joints().count(), JOINTS);
    // Feet, head and hands end their chains.
    assert_eq!(bvh.joints().filter(|j| j.data().has_end_site()).count(), 5);
    assert_eq!(bvh.frames().count(), joints.len());
    assert!((bvh.frame_time().as_secs_f64() - 0.05).abs() < 1e-9);
    let root = bvh.root_joint().unwrap();
    assert_eq!(root.data().channels().len(), 6);
    // The root's Y position channel in frame 0 is the pelvis height in centimetres.
    let y = root.data().channels()[1];
    assert!((bvh.get_motion(0, &y) - joints[0][0].y * 100.0).abs() < 1e-3);
}

#[test]
fn other_frame_rates_are_resampled_to_20_fps() {
    let (text, joints) = synthetic_bvh(4, 2, ExportUnits::Centimetres);
    // Declare the same frames as 40 fps: every second one lands on a 20 fps sample.
    let text = text.replace("Frame Time: 0.050000", "Frame Time: 0.025000");
    let imported = import_bvh(&parse_bvh(&text).unwrap(), &ImportOptions::default()).unwrap();
    assert_eq!(imported.joints.len(), (joints.len() - 1) / 2 + 1);
    let every_other: Vec<_> = joints.iter().step_by(2).copied().collect();
    assert!(max_error(&imported.joints, &every_other) < ROUND_TRIP_M);
    assert!((imported.source_fps - 40.0).abs() < 1e-6);
}

#[test]
fn root_position_channels_are_world_positions_whatever_the_root_offset() {
    // LAFAN1 and Blender's exporter write the root's rest position into its OFFSET and its world
    // position into the channels: the OFFSET must not be added on.
    let (text, joints) = synthetic_bvh(3, 1, ExportUnits::Centimetres);
    let moved = text.replacen("OFFSET 0.000000 0.000000 0.000000", "OFFSET 12.5 93 -7", 1);
    assert_ne!(moved, text, "our root OFFSET is 0 0 0");
    let imported = import_bvh(&parse_bvh(&moved).unwrap(), &ImportOptions::default()).unwrap();
    assert!(max_error(&imported.joints, &joints) < ROUND_TRIP_M);
    // A root without position channels stays at its OFFSET.
    let mut in_motion = false;
    let still: Vec<String> = moved
        .lines()
        .map(|l| {
            if l.starts_with("Frame Time") {
                in_motion = true;
                return l.to_string();
            }
            if in_motion {
                return l.split(' ').skip(3).collect::<Vec<_>>().join(" ");
            }
            l.replacen(
                "CHANNELS 6 Xposition Yposition Zposition Zrotation",
                "CHANNELS 3 Zrotation",
                1,
            )
        })
        .collect();
    let imported = import_bvh(
        &parse_bvh(&still.join("\n")).unwrap(),
        &ImportOptions::default(),
    )
    .unwrap();
    for f in &imported.joints {
        assert!((f[0] - Vec3::new(0.125, 0.93, -0.07)).length() < 1e-6);
    }
}

/// HumanML3D name → Mixamo name (the collar is `LeftShoulder` there).
const MIXAMO: [(&str, &str); JOINTS] = [
    ("pelvis", "mixamorig:Hips"),
    ("left_hip", "mixamorig:LeftUpLeg"),
    ("right_hip", "mixamorig:RightUpLeg"),
    ("spine1", "mixamorig:Spine"),
    ("left_knee", "mixamorig:LeftLeg"),
    ("right_knee", "mixamorig:RightLeg"),
    ("spine2", "mixamorig:Spine1"),
    ("left_ankle", "mixamorig:LeftFoot"),
    ("right_ankle", "mixamorig:RightFoot"),
    ("spine3", "mixamorig:Spine2"),
    ("left_foot", "mixamorig:LeftToeBase"),
    ("right_foot", "mixamorig:RightToeBase"),
    ("neck", "mixamorig:Neck"),
    ("left_collar", "mixamorig:LeftShoulder"),
    ("right_collar", "mixamorig:RightShoulder"),
    ("head", "mixamorig:Head"),
    ("left_shoulder", "mixamorig:LeftArm"),
    ("right_shoulder", "mixamorig:RightArm"),
    ("left_elbow", "mixamorig:LeftForeArm"),
    ("right_elbow", "mixamorig:RightForeArm"),
    ("left_wrist", "mixamorig:LeftHand"),
    ("right_wrist", "mixamorig:RightHand"),
];

fn renamed(text: &str, table: &[(&str, &str)]) -> String {
    text.lines()
        .map(|l| {
            let t = l.trim_start();
            for kw in ["ROOT ", "JOINT "] {
                if let Some(name) = t.strip_prefix(kw) {
                    let new = table.iter().find(|(a, _)| *a == name).map_or(name, |p| p.1);
                    return format!("{}{kw}{new}", &l[..l.len() - t.len()]);
                }
            }
            l.to_string()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn mixamo_names_and_name_maps_import() {
    let (text, joints) = synthetic_bvh(6, 1, ExportUnits::Metres);
    let mixamo = renamed(&text, &MIXAMO);
    let imported = import_bvh(&parse_bvh(&mixamo).unwrap(), &ImportOptions::default()).unwrap();
    assert!((imported.scale - 1.0).abs() < 1e-9, "metres detected");
    assert!(max_error(&imported.joints, &joints) < ROUND_TRIP_M);
    // A rig with an unknown head name needs a name map.
    let odd = renamed(&text, &[("head", "Kopf")]);
    let bvh = parse_bvh(&odd).unwrap();
    let err = import_bvh(&bvh, &ImportOptions::default()).unwrap_err();
    assert!(matches!(&err.problem, BvhProblem::UnknownJoints(m) if m == &vec!["head".to_string()]));
    let options = ImportOptions {
        names: NameMap::parse("head = Kopf").unwrap(),
        ..ImportOptions::default()
    };
    let imported = import_bvh(&bvh, &options).unwrap();
    assert!(max_error(&imported.joints, &joints) < ROUND_TRIP_M);
}

fn small_file() -> String {
    let (text, _) = synthetic_bvh(1, 0, ExportUnits::Centimetres);
    text
}

/// Line (1-based) of the first frame of motion.
fn first_frame_line(text: &str) -> usize {
    text.lines()
        .position(|l| l.starts_with("Frame Time"))
        .unwrap()
        + 2
}

#[test]
fn wrong_channel_count_names_the_line() {
    let text = small_file();
    let line = first_frame_line(&text) + 3;
    let broken: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                l.rsplit_once(' ').unwrap().0.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    let err = parse_bvh(&broken.join("\n")).unwrap_err();
    assert_eq!(err.line, Some(line));
    assert!(matches!(
        err.problem,
        BvhProblem::ChannelCount {
            frame: 3,
            found: 68,
            expected: 69
        }
    ));
    assert!(err.to_string().contains(&format!("line {line}")));
}

#[test]
fn non_numeric_values_name_the_line_and_token() {
    let text = small_file().replacen("OFFSET 10.307397", "OFFSET ten", 1);
    let err = parse_bvh(&text).unwrap_err();
    assert!(matches!(&err.problem, BvhProblem::Number { token } if token == "ten"));
    assert_eq!(
        err.line,
        text.lines()
            .position(|l| l.contains("OFFSET ten"))
            .map(|i| i + 1)
    );
    let line = first_frame_line(&small_file());
    let text: Vec<String> = small_file()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                l.replacen(' ', " 1.0.0 ", 1)
            } else {
                l.into()
            }
        })
        .collect();
    let err = parse_bvh(&text.join("\n")).unwrap_err();
    assert_eq!(err.line, Some(line));
    assert!(matches!(&err.problem, BvhProblem::Number { token } if token == "1.0.0"));
}

#[test]
fn channel_declaration_mismatch_is_reported() {
    let text = small_file().replacen(
        "CHANNELS 3 Zrotation Xrotation Yrotation",
        "CHANNELS 4 Zrotation Xrotation Yrotation",
        1,
    );
    let err = parse_bvh(&text).unwrap_err();
    assert!(matches!(
        err.problem,
        BvhProblem::ChannelDeclaration {
            declared: 4,
            listed: 3
        }
    ));
    let text = small_file().replacen(
        "Zrotation Xrotation Yrotation",
        "Zrotation Wrotation Yrotation",
        1,
    );
    let err = parse_bvh(&text).unwrap_err();
    assert!(matches!(&err.problem, BvhProblem::UnknownChannel { name } if name == "Wrotation"));
}

#[test]
fn truncated_files_are_errors_never_panics() {
    let text = small_file();
    let lines: Vec<&str> = text.lines().collect();
    // Cut in the motion: fewer frames than declared.
    let cut = lines[..lines.len() - 2].join("\n");
    let err = parse_bvh(&cut).unwrap_err();
    assert!(
        matches!(err.problem, BvhProblem::FrameCount { .. }),
        "{err}"
    );
    // Cut anywhere: always an error or a shorter valid file, never a panic.
    let bytes = text.as_bytes();
    for end in (0..bytes.len()).step_by(bytes.len() / 211 + 1) {
        let part = String::from_utf8_lossy(&bytes[..end]);
        if let Ok(bvh) = parse_bvh(&part) {
            let _ = import_bvh(&bvh, &ImportOptions::default());
        }
    }
    semboost_motion::assert_err!(
        parse_bvh(""),
        Err(semboost_motion::bvh::BvhError {
            problem: semboost_motion::bvh::BvhProblem::UnexpectedEnd { .. },
            ..
        })
    );
    semboost_motion::assert_err!(
        parse_bvh("HIERARCHY\nROOT Hips\n{\n"),
        Err(semboost_motion::bvh::BvhError {
            problem: semboost_motion::bvh::BvhProblem::UnexpectedEnd { .. },
            ..
        })
    );
    semboost_motion::assert_err!(
        parse_bvh("\u{0}\u{1}garbage MOTION"),
        Err(semboost_motion::bvh::BvhError {
            problem: semboost_motion::bvh::BvhProblem::UnexpectedEnd { .. },
            ..
        })
    );
}

#[test]
fn unknown_joints_are_listed() {
    let text = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Tail\n\t{\n\t\tOFFSET 0 -10 -5\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 0 -5\n\t\t}\n\t}\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 90 0 0 0 0 0 0 0\n";
    let bvh = parse_bvh(text).unwrap();
    assert_eq!(bvh.joints.len(), 2);
    let err = import_bvh(&bvh, &ImportOptions::default()).unwrap_err();
    match err.problem {
        BvhProblem::UnknownJoints(missing) => assert_eq!(missing.len(), 21),
        other => panic!("{other:?}"),
    }
}
