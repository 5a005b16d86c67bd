//! The HumanML3D 22-joint skeleton (T2M `paramUtil.py`, `motion_representation.ipynb`).
//!
//! Every constant here is checked against `testdata/reference/humanml3d/constants.json` by the
//! golden tests in `tests/golden_constants.rs`.

/// Number of joints of the HumanML3D skeleton.
pub const JOINTS: usize = 22;

/// Frame rate of HumanML3D motions (frames per second).
pub const FPS: f32 = 20.0;

/// Joint names in HumanML3D order (SMPL's first 22 joints).
pub const JOINT_NAMES: [&str; JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
];

/// Named joint indices, for code that would otherwise hard-code numbers.
pub mod joint {
    pub const PELVIS: usize = 0;
    pub const LEFT_HIP: usize = 1;
    pub const RIGHT_HIP: usize = 2;
    pub const SPINE1: usize = 3;
    pub const LEFT_KNEE: usize = 4;
    pub const RIGHT_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const LEFT_ANKLE: usize = 7;
    pub const RIGHT_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const LEFT_FOOT: usize = 10;
    pub const RIGHT_FOOT: usize = 11;
    pub const NECK: usize = 12;
    pub const LEFT_COLLAR: usize = 13;
    pub const RIGHT_COLLAR: usize = 14;
    pub const HEAD: usize = 15;
    pub const LEFT_SHOULDER: usize = 16;
    pub const RIGHT_SHOULDER: usize = 17;
    pub const LEFT_ELBOW: usize = 18;
    pub const RIGHT_ELBOW: usize = 19;
    pub const LEFT_WRIST: usize = 20;
    pub const RIGHT_WRIST: usize = 21;
}

/// Parent of each joint (`-1` for the root).
pub const PARENTS: [i32; JOINTS] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
];

/// Unit bone directions of the T2M skeleton (`t2m_raw_offsets`).
pub const RAW_OFFSETS: [[f32; 3]; JOINTS] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
];

/// The kinematic chains (`t2m_kinematic_chain`): right leg, left leg, spine to head, right arm,
/// left arm. Each starts at the joint it hangs from.
pub const KINEMATIC_CHAIN: [&[usize]; 5] = [
    &[0, 2, 5, 8, 11],
    &[0, 1, 4, 7, 10],
    &[0, 3, 6, 9, 12, 15],
    &[9, 14, 17, 19, 21],
    &[9, 13, 16, 18, 20],
];

/// Target skeleton offsets (`raw_offsets * bone_length`) every clip is retargeted onto. The
/// reference measures them on AMASS clip 000021; see the reference README for why these values.
pub const TARGET_OFFSETS: [[f32; 3]; JOINTS] = [
    [0.0, 0.0, 0.0],
    [0.10307397, 0.0, 0.0],
    [-0.10988336, 0.0, 0.0],
    [0.0, 0.13156824, 0.0],
    [0.0, -0.3936232, 0.0],
    [0.0, -0.39018822, 0.0],
    [0.0, 0.14319022, 0.0],
    [0.0, -0.432433, 0.0],
    [0.0, -0.4256434, 0.0],
    [0.0, 0.05736474, 0.0],
    [0.0, 0.0, 0.14338179],
    [0.0, 0.0, 0.14941905],
    [0.0, 0.21936005, 0.0],
    [0.1374868, 0.0, 0.0],
    [-0.1433828, 0.0, 0.0],
    [0.0, 0.0, 0.103039205],
    [0.0, -0.13161395, 0.0],
    [0.0, -0.12298439, 0.0],
    [0.0, -0.2568399, 0.0],
    [0.0, -0.26309186, 0.0],
    [0.0, -0.2660118, 0.0],
    [0.0, -0.2698763, 0.0],
];

/// Joints whose positions define the facing: right hip, left hip, right shoulder, left shoulder
/// (`face_joint_indx`).
pub const FACE_JOINTS: [usize; 4] = [2, 1, 17, 16];

/// Left foot joints (ankle, toe) used for foot contacts (`fid_l`).
pub const LEFT_FOOT_JOINTS: [usize; 2] = [7, 10];
/// Right foot joints (ankle, toe) used for foot contacts (`fid_r`).
pub const RIGHT_FOOT_JOINTS: [usize; 2] = [8, 11];

/// Leg joints used by the reference to measure leg length for retargeting (`l_idx1`, `l_idx2`).
pub const LEG_LENGTH_JOINTS: (usize, usize) = (5, 8);

/// Squared-displacement threshold below which a foot joint counts as in contact (`feet_thre`).
pub const FEET_THRESHOLD: f32 = 0.002;

/// Length of each bone of the target skeleton (`|TARGET_OFFSETS[j]|`).
pub fn target_bone_length(j: usize) -> f32 {
    let [x, y, z] = TARGET_OFFSETS[j];
    (x * x + y * y + z * z).sqrt()
}

/// Children of `j`, in index order.
pub fn children(j: usize) -> impl Iterator<Item = usize> {
    (0..JOINTS).filter(move |&c| PARENTS[c] == j as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_before_children() {
        for (j, &p) in PARENTS.iter().enumerate().skip(1) {
            assert!((p as usize) < j, "joint {j} has parent {p}");
        }
        assert_eq!(PARENTS[0], -1);
    }

    #[test]
    fn chains_follow_parents() {
        for chain in KINEMATIC_CHAIN {
            for pair in chain.windows(2) {
                assert_eq!(PARENTS[pair[1]], pair[0] as i32);
            }
        }
    }

    #[test]
    fn target_offsets_point_along_raw_offsets() {
        for j in 1..JOINTS {
            let len = target_bone_length(j);
            for k in 0..3 {
                assert!((TARGET_OFFSETS[j][k] - RAW_OFFSETS[j][k] * len).abs() < 1e-7);
            }
        }
    }
}
