//! Forward kinematics in the joint-rotation convention of docs/design.md §Motion conventions
//! (SMPL/BVH): `G[j] = G[parent(j)] · L[j]`, `p[j] = p[parent(j)] + G[parent(j)] · offset[j]`,
//! with the root's `G[0] = L[0]` in the world frame and `p[0]` the root translation.
//!
//! This is the convention of the `--rotations` files, the 269 rotation block and BVH. HumanML3D's
//! own IK/FK (rotation attached to the bone *ending* at a joint) lives in [`crate::features`].

use glam::{Quat, Vec3};

use crate::skeleton::{JOINTS, PARENTS};

/// World (global) rotations `G` of one frame from its local rotations `L`.
pub fn world_rotations_frame(local: &[Quat; JOINTS]) -> [Quat; JOINTS] {
    let mut world = [Quat::IDENTITY; JOINTS];
    world[0] = local[0];
    for j in 1..JOINTS {
        world[j] = world[PARENTS[j] as usize] * local[j];
    }
    world
}

/// World rotations for every frame.
pub fn world_rotations(local_rots: &[[Quat; JOINTS]]) -> Vec<[Quat; JOINTS]> {
    local_rots.iter().map(world_rotations_frame).collect()
}

/// Local rotations `L[j] = G[parent]⁻¹ · G[j]` of one frame from its world rotations.
pub fn local_rotations_frame(world: &[Quat; JOINTS]) -> [Quat; JOINTS] {
    let mut local = [Quat::IDENTITY; JOINTS];
    local[0] = world[0];
    for j in 1..JOINTS {
        local[j] = world[PARENTS[j] as usize].inverse() * world[j];
    }
    local
}

/// Local rotations for every frame (inverse of [`world_rotations`]).
pub fn local_rotations(world_rots: &[[Quat; JOINTS]]) -> Vec<[Quat; JOINTS]> {
    world_rots.iter().map(local_rotations_frame).collect()
}

/// Joint positions of one frame.
pub fn forward_kinematics_frame(
    local: &[Quat; JOINTS],
    root_pos: Vec3,
    offsets: &[[f32; 3]; JOINTS],
) -> [Vec3; JOINTS] {
    let world = world_rotations_frame(local);
    let mut pos = [Vec3::ZERO; JOINTS];
    pos[0] = root_pos;
    for j in 1..JOINTS {
        let parent = PARENTS[j] as usize;
        pos[j] = pos[parent] + world[parent] * Vec3::from_array(offsets[j]);
    }
    pos
}

/// Joint positions (T, 22) from local rotations (T, 22) and root translations (T).
///
/// # Shapes
/// `local_rots`: T frames of 22 local rotations (root in world frame); `root_pos`: T positions;
/// `offsets`: bone offsets in the parent's rest frame (e.g. [`crate::skeleton::TARGET_OFFSETS`]).
/// Returns `min(local_rots.len(), root_pos.len())` frames, so mismatched inputs never panic;
/// callers that need equal lengths check them first.
pub fn forward_kinematics(
    local_rots: &[[Quat; JOINTS]],
    root_pos: &[Vec3],
    offsets: &[[f32; 3]; JOINTS],
) -> Vec<[Vec3; JOINTS]> {
    local_rots
        .iter()
        .zip(root_pos)
        .map(|(local, &root)| forward_kinematics_frame(local, root, offsets))
        .collect()
}

/// Middle and end joint of a two-bone limb from `hip` (or a shoulder) reaching for `target`, the
/// middle joint (knee, elbow) kept in the plane of its current position (`knee`); the end stops
/// short of a target out of reach. Used by the foot lock of [`crate::cleanup`] and by spatial
/// control ([`crate::control`]).
pub fn two_bone_ik(hip: Vec3, knee: Vec3, target: Vec3, thigh: f32, shin: f32) -> (Vec3, Vec3) {
    let d = target - hip;
    let along = d.try_normalize().unwrap_or(Vec3::NEG_Y);
    let dist = d
        .length()
        .clamp((thigh - shin).abs() + 1e-4, (thigh + shin) * 0.999);
    let a = (thigh * thigh - shin * shin + dist * dist) / (2.0 * dist);
    let h = (thigh * thigh - a * a).max(0.0).sqrt();
    let k = knee - hip;
    let bend = (k - along * k.dot(along))
        .try_normalize()
        .unwrap_or_else(|| along.any_orthonormal_vector());
    (hip + along * a + bend * h, hip + along * dist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{joint, TARGET_OFFSETS};

    fn approx(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() < 1e-5
    }

    #[test]
    fn rest_pose_is_sum_of_offsets() {
        let pos = forward_kinematics_frame(&[Quat::IDENTITY; JOINTS], Vec3::Y, &TARGET_OFFSETS);
        for j in 1..JOINTS {
            let parent = PARENTS[j] as usize;
            assert!(approx(
                pos[j] - pos[parent],
                Vec3::from_array(TARGET_OFFSETS[j])
            ));
        }
    }

    #[test]
    fn root_rotation_turns_whole_body() {
        let mut local = [Quat::IDENTITY; JOINTS];
        local[0] = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let pos = forward_kinematics_frame(&local, Vec3::ZERO, &TARGET_OFFSETS);
        // Left hip offset +X turns to −Z under +90° about Y.
        let hip = pos[joint::LEFT_HIP];
        assert!(approx(hip, Vec3::new(0.0, 0.0, -TARGET_OFFSETS[1][0])));
    }

    #[test]
    fn joint_rotation_moves_children_not_itself() {
        // Rotating the left shoulder swings the elbow, leaves the shoulder where it was.
        let rest = forward_kinematics_frame(&[Quat::IDENTITY; JOINTS], Vec3::ZERO, &TARGET_OFFSETS);
        let mut local = [Quat::IDENTITY; JOINTS];
        local[joint::LEFT_SHOULDER] = Quat::from_rotation_z(1.0);
        let pos = forward_kinematics_frame(&local, Vec3::ZERO, &TARGET_OFFSETS);
        assert!(approx(
            pos[joint::LEFT_SHOULDER],
            rest[joint::LEFT_SHOULDER]
        ));
        assert!(!approx(pos[joint::LEFT_ELBOW], rest[joint::LEFT_ELBOW]));
    }

    #[test]
    fn local_world_round_trip() {
        let local: [Quat; JOINTS] = std::array::from_fn(|j| {
            Quat::from_euler(glam::EulerRot::XYZ, 0.1 * j as f32, 0.2, -0.3)
        });
        let back = local_rotations_frame(&world_rotations_frame(&local));
        for j in 0..JOINTS {
            assert!(back[j].dot(local[j]).abs() > 1.0 - 1e-5);
        }
    }
}
