//! Which BVH joint is which HumanML3D joint: a table of the names used by SMPL exports, LAFAN1,
//! Mixamo and CMU-style rigs, plus user name maps (`HumanML3D_name = BVH_name` per line).
//!
//! Names are compared case-insensitively after dropping namespace prefixes (`mixamorig:Hips`)
//! and the characters ` _-.`, so `Left_Hip`, `leftHip` and `L_Hip` variants all match.

use std::collections::HashMap;

use super::error::{BvhError, BvhProblem};
use crate::skeleton::{JOINTS, JOINT_NAMES};

/// Accepted names per HumanML3D joint for SMPL-style rigs (`pelvis`, `left_hip`, `L_Knee`, …),
/// in joint order (normalised form, see [`normalize`]).
pub const STANDARD_NAMES: [&[&str]; JOINTS] = [
    &["pelvis", "hips", "hip", "root"],
    &["lefthip", "lhip"],
    &["righthip", "rhip"],
    &["spine1"],
    &["leftknee", "lknee"],
    &["rightknee", "rknee"],
    &["spine2"],
    &["leftankle", "lankle"],
    &["rightankle", "rankle"],
    &["spine3"],
    &["leftfoot", "lfoot", "lefttoe"],
    &["rightfoot", "rfoot", "righttoe"],
    &["neck"],
    &["leftcollar", "lcollar"],
    &["rightcollar", "rcollar"],
    &["head"],
    &["leftshoulder", "lshoulder"],
    &["rightshoulder", "rshoulder"],
    &["leftelbow", "lelbow"],
    &["rightelbow", "relbow"],
    &["leftwrist", "lwrist"],
    &["rightwrist", "rwrist"],
];

/// The same for Mixamo / LAFAN1 / CMU-style rigs (`Hips`, `LeftUpLeg`, `LeftLeg`, `LeftFoot` =
/// ankle, `LeftToeBase`, `LeftShoulder` = collar, `LeftArm`, `LeftForeArm`, `LeftHand`). The
/// spine is resolved separately ([`spine_names`]).
const MIXAMO_NAMES: [&[&str]; JOINTS] = [
    &["hips", "pelvis", "root", "hip"],
    &["leftupleg", "leftthigh", "leftupperleg"],
    &["rightupleg", "rightthigh", "rightupperleg"],
    &[],
    &["leftleg", "leftshin", "leftlowerleg", "leftknee"],
    &["rightleg", "rightshin", "rightlowerleg", "rightknee"],
    &[],
    &["leftfoot", "leftankle"],
    &["rightfoot", "rightankle"],
    &[],
    &["lefttoebase", "lefttoe", "lefttoes", "leftball"],
    &["righttoebase", "righttoe", "righttoes", "rightball"],
    &["neck", "neck1"],
    &["leftshoulder", "leftclavicle", "leftcollar"],
    &["rightshoulder", "rightclavicle", "rightcollar"],
    &["head"],
    &["leftarm", "leftupperarm"],
    &["rightarm", "rightupperarm"],
    &["leftforearm", "leftlowerarm", "leftelbow"],
    &["rightforearm", "rightlowerarm", "rightelbow"],
    &["lefthand", "leftwrist"],
    &["righthand", "rightwrist"],
];

/// Names of spine1, spine2, spine3 in a Mixamo-style rig: CMU's `LowerBack, Spine, Spine1` or
/// Mixamo/LAFAN1's `Spine, Spine1, Spine2`.
fn spine_names(has_lower_back: bool) -> [&'static str; 3] {
    if has_lower_back {
        ["lowerback", "spine", "spine1"]
    } else {
        ["spine", "spine1", "spine2"]
    }
}

/// Lower-case name without namespace prefix and separators.
pub fn normalize(name: &str) -> String {
    let base = name.rsplit([':', '|']).next().unwrap_or(name);
    base.chars()
        .filter(|c| !matches!(c, ' ' | '_' | '-' | '.'))
        .flat_map(char::to_lowercase)
        .collect()
}

/// Explicit `HumanML3D joint → BVH joint` names, overriding the table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NameMap {
    pub entries: HashMap<usize, String>,
}

impl NameMap {
    /// Parses `name = bvh_name` lines (`#` comments, blank lines allowed); `name` is a
    /// HumanML3D joint name such as `left_knee`.
    pub fn parse(text: &str) -> Result<Self, BvhError> {
        let mut entries = HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |msg: String| BvhError::at(i + 1, BvhProblem::NameMap(msg));
            let (ours, theirs) = line
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `joint = bvh_name`, found {line:?}")))?;
            let ours = ours.trim();
            let j = JOINT_NAMES
                .iter()
                .position(|n| normalize(n) == normalize(ours))
                .ok_or_else(|| bad(format!("{ours:?} is not a HumanML3D joint name")))?;
            entries.insert(j, theirs.trim().to_string());
        }
        Ok(Self { entries })
    }
}

/// For each HumanML3D joint, the index of the BVH joint it maps to: explicit `map` entries
/// first, then the SMPL table when the file uses SMPL names (`left_hip`/`L_Hip`), else the
/// Mixamo/LAFAN1/CMU table.
pub fn map_joints(bvh_names: &[String], map: &NameMap) -> Result<[usize; JOINTS], BvhError> {
    let norm: Vec<String> = bvh_names.iter().map(|n| normalize(n)).collect();
    let find = |n: &str| norm.iter().position(|b| b == n);
    let smpl = ["lefthip", "lhip", "leftknee", "lknee"]
        .iter()
        .any(|n| find(n).is_some());
    let spine = spine_names(find("lowerback").is_some());
    let mut out = [usize::MAX; JOINTS];
    let mut missing = Vec::new();
    for j in 0..JOINTS {
        if let Some(name) = map.entries.get(&j) {
            match bvh_names.iter().position(|b| b == name) {
                Some(i) => out[j] = i,
                None => missing.push(format!("{} (mapped to {name:?})", JOINT_NAMES[j])),
            }
            continue;
        }
        let spine_slot = [3, 6, 9].iter().position(|&s| s == j);
        let found = match (smpl, spine_slot) {
            (true, _) => STANDARD_NAMES[j].iter().find_map(|c| find(c)),
            (false, Some(k)) => find(spine[k]),
            (false, None) => MIXAMO_NAMES[j].iter().find_map(|c| find(c)),
        };
        match found {
            Some(i) => out[j] = i,
            None => missing.push(JOINT_NAMES[j].to_string()),
        }
    }
    if !missing.is_empty() {
        return Err(BvhError::new(BvhProblem::UnknownJoints(missing)));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn smpl_names_map_in_order() {
        let bvh = names(&JOINT_NAMES);
        let m = map_joints(&bvh, &NameMap::default()).unwrap();
        assert_eq!(m.to_vec(), (0..JOINTS).collect::<Vec<_>>());
    }

    #[test]
    fn mixamo_names_map_to_the_right_joints() {
        let bvh = names(&[
            "mixamorig:Hips",
            "mixamorig:LeftUpLeg",
            "mixamorig:LeftLeg",
            "mixamorig:LeftFoot",
            "mixamorig:LeftToeBase",
            "mixamorig:RightUpLeg",
            "mixamorig:RightLeg",
            "mixamorig:RightFoot",
            "mixamorig:RightToeBase",
            "mixamorig:Spine",
            "mixamorig:Spine1",
            "mixamorig:Spine2",
            "mixamorig:Neck",
            "mixamorig:Head",
            "mixamorig:LeftShoulder",
            "mixamorig:LeftArm",
            "mixamorig:LeftForeArm",
            "mixamorig:LeftHand",
            "mixamorig:RightShoulder",
            "mixamorig:RightArm",
            "mixamorig:RightForeArm",
            "mixamorig:RightHand",
        ]);
        let m = map_joints(&bvh, &NameMap::default()).unwrap();
        let name_of = |j: usize| bvh[m[j]].as_str();
        assert_eq!(name_of(7), "mixamorig:LeftFoot");
        assert_eq!(name_of(10), "mixamorig:LeftToeBase");
        assert_eq!(name_of(13), "mixamorig:LeftShoulder");
        assert_eq!(name_of(16), "mixamorig:LeftArm");
        assert_eq!(name_of(3), "mixamorig:Spine");
        assert_eq!(name_of(6), "mixamorig:Spine1");
        assert_eq!(name_of(9), "mixamorig:Spine2");
    }

    #[test]
    fn name_map_overrides_and_reports_errors_with_lines() {
        let map = NameMap::parse("# custom\nhead = Kopf\n").unwrap();
        assert_eq!(map.entries[&15], "Kopf");
        let err = NameMap::parse("head Kopf").unwrap_err();
        assert_eq!(err.line, Some(1));
        let err = NameMap::parse("\nnose = N").unwrap_err();
        assert_eq!(err.line, Some(2));
    }

    #[test]
    fn missing_joints_are_listed() {
        let err = map_joints(&names(&["Hips", "Spine"]), &NameMap::default()).unwrap_err();
        match err.problem {
            BvhProblem::UnknownJoints(m) => assert!(m.contains(&"head".to_string())),
            other => panic!("{other:?}"),
        }
    }
}
