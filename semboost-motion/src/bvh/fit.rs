//! Joint rotations fitted to joint positions: the inverse kinematics behind
//! [`super::bvh_from_joints`] (issue #17) and the T2M-rest-pose fit that BVH import uses.
//!
//! **Export fit.** A BVH joint has one rotation for all its children, and its children's offsets
//! are fixed in its frame. HumanML3D's own IK (`Skeleton.inverse_kinematics_np`) is no model for
//! that: it gives every *bone* its own rotation, turns the root only about the vertical and lets
//! spine3 follow one child, so its rotations on a BVH rest pose put hips and shoulders 4–10 cm
//! off. Here instead:
//! - the rest skeleton keeps the T2M bone directions (`RAW_OFFSETS`) along the limbs and the
//!   spine, with the clip's mean bone lengths, but the **girdles** (pelvis → both hips + spine1,
//!   spine3 → neck + both collars) take the clip's own shape: each child's direction averaged over
//!   the frames in the girdle's frame (up bone, left–right pair). Real HumanML3D girdles are far
//!   from the T2M right angles (the hips hang ~35° below the horizontal), which was most of the
//!   old error;
//! - a girdle joint's rotation is the least-squares rotation of its children's rest directions
//!   onto their directions in the frame ([`kabsch_rotation`]), exact when the girdle is rigid;
//! - a joint with one child turns its rest direction onto the line from where the fit *placed*
//!   the joint to where the child *is* (so an error at a girdle does not run down the limb), with
//!   the twist about the bone carried over from the previous frame and relaxed towards the
//!   least-twist swing ([`TWIST_RELAX`]), so nothing flips when a bone passes through the
//!   direction opposite to its rest direction;
//! - chain ends (head, wrists, toes) keep their parent's orientation;
//! - consecutive frames' quaternions are put in one hemisphere (dot ≥ 0).
//!
//! Motions on a skeleton with constant bone lengths and rigid girdles (every motion made by
//! forward kinematics, real mocap retargeted by HumanML3D) are reproduced to float precision.
//! Where the girdle deforms from frame to frame (generated motions, the reference's noisy
//! synthetic cases) or bone lengths vary, the residual is what one rotation per joint cannot
//! follow; `docs/bvh.md` gives the measured sizes.

use glam::{Mat3, Quat, Vec3};

use super::kabsch::kabsch_rotation;
use crate::kinematics::local_rotations_frame;
use crate::quaternion::qfix;
use crate::skeleton::{children, joint, JOINTS, PARENTS, RAW_OFFSETS};

/// Fraction of a single-child joint's twist (relative to the least-twist swing from its rest
/// direction) removed per frame when the bone is along its rest direction; the fraction falls to
/// 0 as the bone turns to the opposite direction, where the swing is undefined and only the
/// carried-over twist is continuous. 0.1 at 20 fps relaxes a twist in about half a second.
pub const TWIST_RELAX: f32 = 0.1;
/// `1 + cos` (bone vs rest direction) below which the swing is treated as undefined.
const SWING_SINGULAR: f32 = 1e-4;

/// The girdles: joint, its up child, its left and right children.
const GIRDLES: [(usize, usize, usize, usize); 2] = [
    (
        joint::PELVIS,
        joint::SPINE1,
        joint::LEFT_HIP,
        joint::RIGHT_HIP,
    ),
    (
        joint::SPINE3,
        joint::NECK,
        joint::LEFT_COLLAR,
        joint::RIGHT_COLLAR,
    ),
];

/// How a girdle joint moves its children.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Girdles {
    /// One rotation per girdle joint for all its children: the 22-joint skeleton; exact for
    /// rigid girdles, least-squares otherwise.
    #[default]
    Rigid,
    /// Besides that rotation, each girdle child's bone has its own rotation (written as an
    /// extra zero-offset joint between the girdle joint and the child): exact for any motion
    /// with constant bone lengths, at the price of six extra joints.
    PerBone,
}

/// Joint positions fitted with [`fit_joints`].
#[derive(Debug, Clone, PartialEq)]
pub struct FittedJoints {
    /// Local rotations (T,22; root in world). With [`Girdles::PerBone`] a girdle child's
    /// rotation is relative to its bone's rotation in `bones`.
    pub rotations: Vec<[Quat; JOINTS]>,
    /// [`Girdles::PerBone`] only: per frame, the rotation of the bone ending at each girdle child
    /// relative to its girdle joint (identity at every other joint).
    pub bones: Option<Vec<[Quat; JOINTS]>>,
    /// Bone offsets (m), each in its parent's rest frame.
    pub offsets: [[f32; 3]; JOINTS],
}

/// The girdle children, whose bones get their own rotations with [`Girdles::PerBone`].
pub const GIRDLE_CHILDREN: [usize; 6] = [
    joint::LEFT_HIP,
    joint::RIGHT_HIP,
    joint::SPINE1,
    joint::NECK,
    joint::LEFT_COLLAR,
    joint::RIGHT_COLLAR,
];

/// Local rotations (T,22; root in world) and bone offsets (m, each in its parent's rest frame)
/// that reproduce `joints` on the 22-joint skeleton (module docs; [`Girdles::Rigid`]). Bone
/// lengths are the clip's mean lengths.
pub fn rotations_from_joints(
    joints: &[[Vec3; JOINTS]],
) -> (Vec<[Quat; JOINTS]>, [[f32; 3]; JOINTS]) {
    let fitted = fit_joints(joints, Girdles::Rigid);
    (fitted.rotations, fitted.offsets)
}

/// Rotations (and, with [`Girdles::PerBone`], girdle bone rotations) reproducing `joints`.
pub fn fit_joints(joints: &[[Vec3; JOINTS]], girdles: Girdles) -> FittedJoints {
    let offsets = rest_offsets(joints);
    let per_bone = girdles == Girdles::PerBone;
    let mut rotations: Vec<[Quat; JOINTS]> = Vec::with_capacity(joints.len());
    let mut bones: Vec<[Quat; JOINTS]> = Vec::with_capacity(joints.len());
    for frame in joints {
        let (local, bone) = fit_frame(frame, &offsets, rotations.last(), per_bone);
        rotations.push(local);
        bones.push(bone);
    }
    FittedJoints {
        rotations: qfix(&rotations),
        bones: per_bone.then(|| qfix(&bones)),
        offsets,
    }
}

/// Mean length of each bone over the clip (0 for the root and for an empty clip).
fn mean_lengths(joints: &[[Vec3; JOINTS]]) -> [f32; JOINTS] {
    let n = joints.len().max(1) as f32;
    std::array::from_fn(|j| match j {
        0 => 0.0,
        _ => {
            let p = PARENTS[j] as usize;
            joints.iter().map(|f| (f[j] - f[p]).length()).sum::<f32>() / n
        }
    })
}

/// The rest skeleton: T2M directions with mean lengths, girdle children along their mean
/// directions in the girdle's frame.
fn rest_offsets(joints: &[[Vec3; JOINTS]]) -> [[f32; 3]; JOINTS] {
    let lengths = mean_lengths(joints);
    let mut offsets: [[f32; 3]; JOINTS] =
        std::array::from_fn(|j| (Vec3::from_array(RAW_OFFSETS[j]) * lengths[j]).to_array());
    for (g, up, left, right) in GIRDLES {
        let kids: Vec<usize> = children(g).collect();
        let mut sums = vec![Vec3::ZERO; kids.len()];
        for f in joints {
            let frame = girdle_frame(f[up] - f[g], f[left] - f[right]).inverse();
            for (sum, &c) in sums.iter_mut().zip(&kids) {
                *sum += frame * (f[c] - f[g]).normalize_or_zero();
            }
        }
        for (sum, &c) in sums.iter().zip(&kids) {
            // An empty clip or a girdle collapsed in every frame keeps the T2M direction.
            if sum.length() > 1e-6 {
                offsets[c] = (sum.normalize() * lengths[c]).to_array();
            }
        }
    }
    offsets
}

/// World rotation whose +Y is `up` and whose +X is `across` made perpendicular to it.
fn girdle_frame(up: Vec3, across: Vec3) -> Quat {
    let y = up.normalize_or(Vec3::Y);
    let mut x = across - y * across.dot(y);
    if x.length_squared() < 1e-12 {
        x = y.any_orthonormal_vector();
    }
    let x = x.normalize();
    Quat::from_mat3(&Mat3::from_cols(x, y, x.cross(y))).normalize()
}

/// Local rotations of one frame on the rest skeleton `offsets`, and the girdle bones' rotations
/// (identity unless `per_bone`); `previous` (the last frame's local rotations) carries the twist
/// of single-child joints over.
fn fit_frame(
    pos: &[Vec3; JOINTS],
    offsets: &[[f32; 3]; JOINTS],
    previous: Option<&[Quat; JOINTS]>,
    per_bone: bool,
) -> ([Quat; JOINTS], [Quat; JOINTS]) {
    let mut world = [Quat::IDENTITY; JOINTS];
    let mut local = [Quat::IDENTITY; JOINTS];
    let mut bones = [Quat::IDENTITY; JOINTS];
    // Where the fitted skeleton puts each joint; children aim from there.
    let mut placed = [Vec3::ZERO; JOINTS];
    placed[0] = pos[0];
    for j in 0..JOINTS {
        let parent_world = match j {
            0 => Quat::IDENTITY,
            _ => world[PARENTS[j] as usize] * bones[j],
        };
        let kids: Vec<usize> = children(j).collect();
        local[j] = match kids.as_slice() {
            [] => Quat::IDENTITY,
            [c] => {
                let rest = rest_direction(offsets, *c);
                let bone = parent_world.inverse() * aim_target(pos, &placed, offsets, j, *c);
                aim(rest, bone, previous.map(|p| p[j]))
            }
            _ => {
                let rest: Vec<Vec3> = kids.iter().map(|&c| rest_direction(offsets, c)).collect();
                let target: Vec<Vec3> = kids
                    .iter()
                    .map(|&c| (pos[c] - placed[j]).normalize_or_zero())
                    .collect();
                let start = GIRDLES
                    .iter()
                    .find(|girdle| girdle.0 == j)
                    .map(|&(g, up, left, right)| {
                        girdle_frame(pos[up] - pos[g], pos[left] - pos[right])
                    })
                    .or_else(|| previous.map(|p| parent_world * p[j]))
                    .unwrap_or(parent_world);
                let weights = vec![1.0; kids.len()];
                parent_world.inverse() * kabsch_rotation(&rest, &target, &weights, start)
            }
        };
        world[j] = (parent_world * local[j]).normalize();
        for &c in &kids {
            if per_bone && kids.len() > 1 {
                // The bone's own swing from where the girdle rotation left it onto the child.
                let bone = world[j].inverse() * (pos[c] - placed[j]);
                if let Some(b) = bone.try_normalize() {
                    bones[c] = arc(rest_direction(offsets, c), b);
                }
            }
            placed[c] = placed[j] + world[j] * (bones[c] * Vec3::from_array(offsets[c]));
        }
    }
    (local, bones)
}

/// World direction for the bone `j → c`: from where the fit placed `j` to where `c` is (the
/// child then lands as near as the bone's length allows), blended towards the bone's own
/// direction as the placement error grows to half the bone's length — past that, aiming from
/// the misplaced joint would swing a short bone (a foot under a misplaced ankle) wildly.
fn aim_target(
    pos: &[Vec3; JOINTS],
    placed: &[Vec3; JOINTS],
    offsets: &[[f32; 3]; JOINTS],
    j: usize,
    c: usize,
) -> Vec3 {
    let from_placed = (pos[c] - placed[j]).normalize_or_zero();
    let own = (pos[c] - pos[j]).normalize_or_zero();
    let length = Vec3::from_array(offsets[c]).length();
    let w = ((placed[j] - pos[j]).length() / (0.5 * length).max(1e-6)).min(1.0);
    from_placed.lerp(own, w)
}

/// Unit rest direction of the bone ending at `c` (T2M's where the bone has no length).
fn rest_direction(offsets: &[[f32; 3]; JOINTS], c: usize) -> Vec3 {
    Vec3::from_array(offsets[c]).normalize_or(Vec3::from_array(RAW_OFFSETS[c]))
}

/// Local rotation turning the unit `rest` direction onto `bone` (parent frame): the least-twist
/// swing, with the twist of `previous` carried over and relaxed by [`TWIST_RELAX`].
fn aim(rest: Vec3, bone: Vec3, previous: Option<Quat>) -> Quat {
    let Some(b) = bone.try_normalize() else {
        // A zero-length bone has no direction: keep the last rotation.
        return previous.unwrap_or(Quat::IDENTITY);
    };
    let swing = arc(rest, b);
    let Some(prev) = previous else {
        return swing;
    };
    let carried = (arc((prev * rest).normalize_or(rest), b) * prev).normalize();
    let along = 1.0 + rest.dot(b);
    if along < SWING_SINGULAR {
        return carried;
    }
    // `carried = swing · twist` with `twist` about `rest`; shrink its angle.
    let mut twist = swing.inverse() * carried;
    if twist.w < 0.0 {
        twist = -twist;
    }
    let angle = 2.0
        * Vec3::new(twist.x, twist.y, twist.z)
            .dot(rest)
            .atan2(twist.w);
    let keep = 1.0 - TWIST_RELAX * 0.5 * along;
    (swing * Quat::from_axis_angle(rest, angle * keep)).normalize()
}

/// The shortest rotation from unit `from` to unit `to`, in f64: glam's `from_rotation_arc`
/// returns the identity below ~1.4 mrad (a 0.6 mm miss at the end of a shin).
fn arc(from: Vec3, to: Vec3) -> Quat {
    let (a, b) = (from.as_dvec3(), to.as_dvec3());
    let w = 1.0 + a.dot(b);
    if w < 1e-12 {
        // Opposite: half a turn about any axis perpendicular to both.
        return Quat::from_axis_angle(from.any_orthonormal_vector(), std::f32::consts::PI);
    }
    let c = a.cross(b);
    glam::DQuat::from_xyzw(c.x, c.y, c.z, w)
        .normalize()
        .as_quat()
}

/// World rotations on the **T2M rest pose** (every bone along `RAW_OFFSETS`) reproducing one
/// frame's bone directions — the convention of imported rotations (`new_joint_rots`, the 269
/// block). `guess` (world rotations) sets the twist of single-child joints and the orientation of
/// chain ends; the girdles take the frame of their up bone and their left–right pair.
pub(crate) fn fit_world_rotations(
    pos: &[Vec3; JOINTS],
    guess: Option<&[Quat; JOINTS]>,
) -> [Quat; JOINTS] {
    let mut g = [Quat::IDENTITY; JOINTS];
    for j in 0..JOINTS {
        let kids: Vec<usize> = children(j).collect();
        let parent_rot = if j == 0 {
            Quat::IDENTITY
        } else {
            g[PARENTS[j] as usize]
        };
        let base = guess.map_or(parent_rot, |gs| gs[j]);
        g[j] = match kids.as_slice() {
            [] => base,
            [c] => {
                let rest = base * Vec3::from_array(RAW_OFFSETS[*c]);
                let bone = (pos[*c] - pos[j]).normalize_or(rest);
                (Quat::from_rotation_arc(rest.normalize(), bone) * base).normalize()
            }
            _ => {
                let (up, left, right) = if j == joint::PELVIS {
                    (joint::SPINE1, joint::LEFT_HIP, joint::RIGHT_HIP)
                } else {
                    (joint::NECK, joint::LEFT_COLLAR, joint::RIGHT_COLLAR)
                };
                girdle_frame(pos[up] - pos[j], pos[left] - pos[right])
            }
        };
    }
    g
}

/// Local rotations of [`fit_world_rotations`].
pub(crate) fn fit_local_rotations(
    pos: &[Vec3; JOINTS],
    guess: Option<&[Quat; JOINTS]>,
) -> [Quat; JOINTS] {
    local_rotations_frame(&fit_world_rotations(pos, guess))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;

    fn max_error(a: &[[Vec3; JOINTS]], b: &[[Vec3; JOINTS]]) -> f32 {
        a.iter()
            .zip(b)
            .flat_map(|(x, y)| (0..JOINTS).map(move |j| (x[j] - y[j]).length()))
            .fold(0.0, f32::max)
    }

    /// A rig with SMPL-like girdles (hips below the pelvis, collars above spine3).
    fn smpl_like_offsets() -> [[f32; 3]; JOINTS] {
        let mut o = crate::skeleton::TARGET_OFFSETS;
        o[joint::LEFT_HIP] = [0.06, -0.09, -0.01];
        o[joint::RIGHT_HIP] = [-0.06, -0.09, -0.01];
        o[joint::SPINE1] = [0.0, 0.11, -0.03];
        o[joint::NECK] = [0.0, 0.21, -0.03];
        o[joint::LEFT_COLLAR] = [0.08, 0.11, -0.02];
        o[joint::RIGHT_COLLAR] = [-0.08, 0.11, -0.02];
        o
    }

    #[test]
    fn rigid_girdles_off_the_t2m_angles_are_reproduced() {
        let offsets = smpl_like_offsets();
        let rots: Vec<[Quat; JOINTS]> = (0..30)
            .map(|t| {
                let a = t as f32 * 0.1;
                std::array::from_fn(|j| {
                    Quat::from_euler(
                        glam::EulerRot::YXZ,
                        0.3 * (a + j as f32).sin() + if j == 0 { a } else { 0.0 },
                        0.4 * (0.7 * a + j as f32).cos(),
                        0.2 * (1.3 * a).sin(),
                    )
                })
            })
            .collect();
        let root: Vec<Vec3> = (0..30)
            .map(|t| Vec3::new(0.02 * t as f32, 0.9, 0.0))
            .collect();
        let joints = forward_kinematics(&rots, &root, &offsets);
        let (fit, fit_offsets) = rotations_from_joints(&joints);
        let back = forward_kinematics(&fit, &root, &fit_offsets);
        assert!(
            max_error(&back, &joints) < 1e-5,
            "{}",
            max_error(&back, &joints)
        );
    }

    #[test]
    fn per_bone_girdles_follow_a_deforming_girdle() {
        // Hips that swing against the pelvis from frame to frame: no single pelvis rotation
        // can follow them, a rotation per girdle bone can.
        let mut rots = vec![[Quat::IDENTITY; JOINTS]; 20];
        let mut joints = Vec::new();
        for (t, local) in rots.iter_mut().enumerate() {
            let rest = smpl_like_offsets();
            let swing = |j: usize, q: Quat| (q * Vec3::from_array(rest[j])).to_array();
            let mut offsets = rest;
            offsets[joint::LEFT_HIP] = swing(
                joint::LEFT_HIP,
                Quat::from_rotation_z(0.3 * (t as f32 * 0.4).sin()),
            );
            offsets[joint::NECK] = swing(
                joint::NECK,
                Quat::from_rotation_x(0.2 * (t as f32 * 0.3).cos()),
            );
            local[joint::LEFT_KNEE] = Quat::from_rotation_x(0.05 * t as f32);
            joints.extend(forward_kinematics(&[*local], &[Vec3::Y], &offsets));
        }
        let root = vec![Vec3::Y; 20];
        let rigid = fit_joints(&joints, Girdles::Rigid);
        let back = forward_kinematics(&rigid.rotations, &root, &rigid.offsets);
        assert!(
            max_error(&back, &joints) > 5e-3,
            "the girdle really deforms"
        );
        let fitted = fit_joints(&joints, Girdles::PerBone);
        let bones = fitted.bones.as_ref().unwrap();
        // FK with each girdle child's bone rotation folded into its offset.
        let back: Vec<[Vec3; JOINTS]> = (0..20)
            .map(|t| {
                let world = crate::kinematics::world_rotations_frame(&fitted.rotations[t]);
                let mut p = [Vec3::ZERO; JOINTS];
                p[0] = root[t];
                let mut g = world;
                for j in 1..JOINTS {
                    let parent = PARENTS[j] as usize;
                    let carrier = g[parent] * bones[t][j];
                    p[j] = p[parent] + carrier * Vec3::from_array(fitted.offsets[j]);
                    g[j] = carrier * fitted.rotations[t][j];
                }
                p
            })
            .collect();
        assert!(
            max_error(&back, &joints) < 1e-5,
            "{}",
            max_error(&back, &joints)
        );
    }

    #[test]
    fn a_bone_through_its_opposite_direction_does_not_flip() {
        // A forearm swinging from down (its rest direction) through straight up and back.
        let rest = Vec3::NEG_Y;
        let mut prev: Option<Quat> = None;
        for t in 0..=80 {
            let a = std::f32::consts::PI * (t as f32 / 40.0);
            let bone = Quat::from_rotation_z(a) * Quat::from_rotation_x(0.001) * rest;
            let q = aim(rest, bone, prev);
            assert!((q * rest - bone.normalize()).length() < 1e-5);
            if let Some(p) = prev {
                // Consecutive frames are 4.5° apart; a twist flip would be ~180°.
                assert!(
                    q.dot(p).abs() > (10f32.to_radians() / 2.0).cos(),
                    "frame {t}"
                );
            }
            prev = Some(q);
        }
    }
}
