//! HumanML3D motions → BVH on the 22-joint skeleton, from joint rotations (exact) or from joint
//! positions alone (rotations and the girdles' rest shape fitted by [`super::fit`]).
//!
//! The rest pose is the T2M one: each bone along its `RAW_OFFSETS` direction (legs and arms
//! straight down, feet and head forward); from positions, the hips, spine1, neck and collars sit
//! where the clip's girdles put them. Joint names are the HumanML3D (SMPL) names.

use glam::{Quat, Vec3};

use super::euler::quat_to_euler_zxy;
pub use super::fit::{fit_joints, rotations_from_joints, FittedJoints, Girdles, GIRDLE_CHILDREN};
use super::{Bvh, BvhJoint, Channel};
use crate::skeleton::{children, joint, JOINTS, JOINT_NAMES, PARENTS};

/// Length units of a written file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExportUnits {
    /// Centimetres (the usual BVH unit; Blender's importer scales it with its "Scale" option).
    #[default]
    Centimetres,
    Metres,
}

impl ExportUnits {
    /// File units per metre.
    pub fn per_metre(self) -> f32 {
        match self {
            ExportUnits::Centimetres => 100.0,
            ExportUnits::Metres => 1.0,
        }
    }
}

const ROOT_CHANNELS: [Channel; 6] = [
    Channel::Xposition,
    Channel::Yposition,
    Channel::Zposition,
    Channel::Zrotation,
    Channel::Xrotation,
    Channel::Yrotation,
];
const JOINT_CHANNELS: [Channel; 3] = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];

/// End-site offsets (m) of the chain ends in their joint's frame: toes forward, head up, hands
/// down (they only give viewers a bone to draw).
fn end_site(j: usize) -> Option<Vec3> {
    match j {
        joint::LEFT_FOOT | joint::RIGHT_FOOT => Some(Vec3::new(0.0, 0.0, 0.05)),
        joint::HEAD => Some(Vec3::new(0.0, 0.1, 0.0)),
        joint::LEFT_WRIST | joint::RIGHT_WRIST => Some(Vec3::new(0.0, -0.08, 0.0)),
        _ => None,
    }
}

/// A BVH of local rotations (T,22; root in world) and root positions (T) on a skeleton with
/// bone `offsets` (m), at `fps`.
pub fn bvh_from_rotations(
    rotations: &[[Quat; JOINTS]],
    root: &[Vec3],
    offsets: &[[f32; 3]; JOINTS],
    fps: f32,
    units: ExportUnits,
) -> Bvh {
    build(rotations, None, root, offsets, fps, units)
}

/// One joint of a written hierarchy: a skeleton joint, or (with [`Girdles::PerBone`]) the bone
/// from a girdle joint to its child `c`, named `<girdle>_to_<c>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Node {
    Joint(usize),
    Bone(usize),
}

/// The hierarchy in the depth-first order a BVH file lists it (children in index order), each
/// node with the index of its parent node.
fn hierarchy(per_bone: bool) -> Vec<(Node, Option<usize>)> {
    fn visit(
        j: usize,
        parent: Option<usize>,
        per_bone: bool,
        out: &mut Vec<(Node, Option<usize>)>,
    ) {
        let me = out.len();
        out.push((Node::Joint(j), parent));
        for c in children(j) {
            if per_bone && GIRDLE_CHILDREN.contains(&c) {
                let bone = out.len();
                out.push((Node::Bone(c), Some(me)));
                visit(c, Some(bone), per_bone, out);
            } else {
                visit(c, Some(me), per_bone, out);
            }
        }
    }
    let mut out = Vec::with_capacity(JOINTS + GIRDLE_CHILDREN.len());
    visit(0, None, per_bone, &mut out);
    out
}

/// The BVH of local `rotations` and, when given, the girdle `bones` ([`FittedJoints::bones`]).
fn build(
    rotations: &[[Quat; JOINTS]],
    bones: Option<&[[Quat; JOINTS]]>,
    root: &[Vec3],
    offsets: &[[f32; 3]; JOINTS],
    fps: f32,
    units: ExportUnits,
) -> Bvh {
    let s = units.per_metre();
    let nodes = hierarchy(bones.is_some());
    let joints = nodes
        .iter()
        .map(|&(node, parent)| match node {
            Node::Joint(j) => BvhJoint {
                name: JOINT_NAMES[j].to_string(),
                parent,
                // The root's OFFSET is the rest pose only; its channels carry the motion.
                offset: if j == 0 {
                    Vec3::ZERO
                } else {
                    Vec3::from_array(offsets[j]) * s
                },
                channels: if j == 0 {
                    ROOT_CHANNELS.to_vec()
                } else {
                    JOINT_CHANNELS.to_vec()
                },
                end_site: end_site(j).map(|e| e * s),
            },
            Node::Bone(c) => BvhJoint {
                name: format!("{}_to_{}", JOINT_NAMES[PARENTS[c] as usize], JOINT_NAMES[c]),
                parent,
                // At the girdle joint: it only turns the child's offset.
                offset: Vec3::ZERO,
                channels: JOINT_CHANNELS.to_vec(),
                end_site: None,
            },
        })
        .collect::<Vec<_>>();
    let frames = rotations.len().min(root.len());
    let mut motion = Vec::with_capacity(frames * (6 + 3 * (nodes.len() - 1)));
    let mut previous: Vec<Option<[f32; 3]>> = vec![None; nodes.len()];
    for t in 0..frames {
        for (i, &(node, _)) in nodes.iter().enumerate() {
            let q = match node {
                Node::Joint(j) => rotations[t][j],
                Node::Bone(c) => bones.map_or(Quat::IDENTITY, |b| b[t][c]),
            };
            if node == Node::Joint(0) {
                let p = root[t] * s;
                motion.extend_from_slice(&[p.x, p.y, p.z]);
            }
            let angles = unwrap_angles(quat_to_euler_zxy(q), previous[i]);
            previous[i] = Some(angles);
            motion.extend_from_slice(&angles);
        }
    }
    Bvh {
        joints,
        frame_time: 1.0 / fps as f64,
        motion,
    }
}

/// ZXY angles `(z, x, y)` (degrees) of the same rotation nearest to `previous`: of the two
/// Euler solutions (`(z, x, y)` and `(z + 180, 180 − x, y + 180)`), each shifted by whole turns,
/// the closer one. Channels then run on through ±180° and through the gimbal instead of jumping
/// (programs that interpolate Euler channels between frames would spin the joint the long way).
fn unwrap_angles(angles: [f32; 3], previous: Option<[f32; 3]>) -> [f32; 3] {
    let Some(prev) = previous else {
        return angles;
    };
    let [z, x, y] = angles;
    let near = |a: [f32; 3]| -> [f32; 3] {
        std::array::from_fn(|k| a[k] + 360.0 * ((prev[k] - a[k]) / 360.0).round())
    };
    let distance = |a: &[f32; 3]| (0..3).map(|k| (a[k] - prev[k]).powi(2)).sum::<f32>();
    let first = near(angles);
    let second = near([z + 180.0, 180.0 - x, y + 180.0]);
    if distance(&second) < distance(&first) {
        second
    } else {
        first
    }
}

/// A BVH of joint positions (T,22, m) on the 22-joint skeleton, rotations fitted by
/// [`rotations_from_joints`].
pub fn bvh_from_joints(joints: &[[Vec3; JOINTS]], fps: f32, units: ExportUnits) -> Bvh {
    bvh_from_joints_with(joints, fps, units, Girdles::Rigid)
}

/// [`bvh_from_joints`] with a choice of [`Girdles`]: [`Girdles::PerBone`] adds a joint
/// `<girdle>_to_<child>` above each of the six girdle children (28 joints) and reproduces every
/// motion with constant bone lengths.
pub fn bvh_from_joints_with(
    joints: &[[Vec3; JOINTS]],
    fps: f32,
    units: ExportUnits,
    girdles: Girdles,
) -> Bvh {
    let fitted = fit_joints(joints, girdles);
    let root: Vec<Vec3> = joints.iter().map(|f| f[0]).collect();
    build(
        &fitted.rotations,
        fitted.bones.as_deref(),
        &root,
        &fitted.offsets,
        fps,
        units,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::skeleton::TARGET_OFFSETS;

    #[test]
    fn fitted_rotations_reproduce_target_skeleton_joints() {
        let clip = semboost_synth::generate_clip(3, 1);
        let (rots, offsets) = rotations_from_joints(&clip.joints);
        let root: Vec<Vec3> = clip.joints.iter().map(|f| f[0]).collect();
        let fk = forward_kinematics(&rots, &root, &offsets);
        for (a, b) in fk.iter().zip(&clip.joints) {
            for j in 0..JOINTS {
                assert!((a[j] - b[j]).length() < 1e-4, "joint {j}");
            }
        }
        for j in 1..JOINTS {
            let want = Vec3::from_array(TARGET_OFFSETS[j]).length();
            assert!((Vec3::from_array(offsets[j]).length() - want).abs() < 1e-5);
        }
    }

    #[test]
    fn unwrapped_angles_are_the_same_rotation_and_continuous() {
        use super::super::euler::euler_to_quat;
        let zxy = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
        // A spin about the vertical through ±180°, and a pitch through the gimbal (x = 90°).
        let spin: Vec<Quat> = (0..90)
            .map(|t| Quat::from_rotation_y((t as f32 * 6.0).to_radians()))
            .collect();
        let pitch: Vec<Quat> = (0..60)
            .map(|t| Quat::from_rotation_x((t as f32 * 3.0).to_radians()))
            .collect();
        for motion in [spin, pitch] {
            let mut prev: Option<[f32; 3]> = None;
            for q in motion {
                let angles = unwrap_angles(quat_to_euler_zxy(q), prev);
                assert!(euler_to_quat(&zxy, &angles).dot(q).abs() > 1.0 - 1e-5);
                if let Some(p) = prev {
                    for k in 0..3 {
                        assert!((angles[k] - p[k]).abs() < 10.0, "{p:?} → {angles:?}");
                    }
                }
                prev = Some(angles);
            }
        }
    }

    #[test]
    fn joints_are_listed_depth_first() {
        let order: Vec<Node> = hierarchy(false).into_iter().map(|n| n.0).collect();
        assert_eq!(order.len(), JOINTS);
        assert_eq!(
            &order[..4],
            &[
                Node::Joint(0),
                Node::Joint(1),
                Node::Joint(4),
                Node::Joint(7)
            ]
        );
        let nodes = hierarchy(true);
        assert_eq!(nodes.len(), JOINTS + 6);
        assert_eq!(nodes[1], (Node::Bone(1), Some(0)));
        assert_eq!(nodes[2], (Node::Joint(1), Some(1)));
    }
}
