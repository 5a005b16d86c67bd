#!/usr/bin/env python3
"""Timing baseline for issue #2: a faithful numpy port of HumanML3D's `process_file`
(motion_representation.ipynb + common/skeleton.py + common/quaternion.py).

The reference runs its quaternion helpers (`qrot_np`, `qbetween_np`, ...) through torch float32;
here they are the same formulas in numpy with the same float32 casts, so the control flow (the
per-chain IK loop, uniform skeleton, gaussian smoothing, every feature block) and the array
work per clip are the reference's. For timing only: `semboost-enhance` is the implementation.

Usage:  python3 process_file_numpy.py [--frames 200] [--repeats 50]
Needs numpy and scipy (pip install numpy scipy). With `--check` it first verifies the port
against testdata/reference/humanml3d/features_from_joints.json.
"""

import argparse
import json
import os
import time

import numpy as np
import scipy.ndimage as filters  # the reference calls filters.gaussian_filter1d

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.join(HERE, "..", "..", "testdata", "reference", "humanml3d")

# --- paramUtil.py -------------------------------------------------------------------------
t2m_raw_offsets = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0],
                            [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1],
                            [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0],
                            [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0]])
t2m_kinematic_chain = [[0, 2, 5, 8, 11], [0, 1, 4, 7, 10], [0, 3, 6, 9, 12, 15],
                       [9, 14, 17, 19, 21], [9, 13, 16, 18, 20]]
l_idx1, l_idx2 = 5, 8
fid_r, fid_l = [8, 11], [7, 10]
face_joint_indx = [2, 1, 17, 16]
joints_num = 22


# --- common/quaternion.py (torch float32 in the reference) --------------------------------
def _f32(x):
    return np.ascontiguousarray(x, dtype=np.float32)


def qinv(q):
    mask = np.ones_like(q)
    mask[..., 1:] = -mask[..., 1:]
    return q * mask


def qmul(q, r):
    original_shape = q.shape
    terms = np.matmul(r.reshape(-1, 4, 1), q.reshape(-1, 1, 4))
    w = terms[:, 0, 0] - terms[:, 1, 1] - terms[:, 2, 2] - terms[:, 3, 3]
    x = terms[:, 0, 1] + terms[:, 1, 0] - terms[:, 2, 3] + terms[:, 3, 2]
    y = terms[:, 0, 2] + terms[:, 1, 3] + terms[:, 2, 0] - terms[:, 3, 1]
    z = terms[:, 0, 3] - terms[:, 1, 2] + terms[:, 2, 1] + terms[:, 3, 0]
    return np.stack((w, x, y, z), axis=1).reshape(original_shape)


def qrot(q, v):
    original_shape = list(v.shape)
    q = q.reshape(-1, 4)
    v = v.reshape(-1, 3)
    qvec = q[:, 1:]
    uv = np.cross(qvec, v, axis=1)
    uuv = np.cross(qvec, uv, axis=1)
    return (v + 2 * (q[:, :1] * uv + uuv)).reshape(original_shape)


def qbetween(v0, v1):
    v = np.cross(v0, v1, axis=-1)
    w = np.sqrt((v0 ** 2).sum(axis=-1, keepdims=True) * (v1 ** 2).sum(axis=-1, keepdims=True)) \
        + (v0 * v1).sum(axis=-1, keepdims=True)
    q = np.concatenate([w, v], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def qinv_np(q):
    return qinv(_f32(q))


def qmul_np(q, r):
    return qmul(_f32(q), _f32(r))


def qrot_np(q, v):
    return qrot(_f32(q), _f32(v))


def qbetween_np(v0, v1):
    return qbetween(_f32(v0), _f32(v1))


def quaternion_to_matrix(quaternions):
    r, i, j, k = (quaternions[..., n] for n in range(4))
    two_s = 2.0 / (quaternions * quaternions).sum(-1)
    o = np.stack((1 - two_s * (j * j + k * k), two_s * (i * j - k * r), two_s * (i * k + j * r),
                  two_s * (i * j + k * r), 1 - two_s * (i * i + k * k), two_s * (j * k - i * r),
                  two_s * (i * k - j * r), two_s * (j * k + i * r), 1 - two_s * (i * i + j * j)), -1)
    return o.reshape(quaternions.shape[:-1] + (3, 3))


def quaternion_to_cont6d_np(quaternions):
    rotation_mat = quaternion_to_matrix(_f32(quaternions))
    return np.concatenate([rotation_mat[..., 0], rotation_mat[..., 1]], axis=-1)


# --- common/skeleton.py -------------------------------------------------------------------
class Skeleton:
    def __init__(self, offset, kinematic_tree):
        self._raw_offset_np = np.asarray(offset, dtype=np.float64)
        self._raw_offset = _f32(offset)
        self._kinematic_tree = kinematic_tree
        self._offset = None
        self._parents = [0] * len(self._raw_offset)
        self._parents[0] = -1
        for chain in self._kinematic_tree:
            for j in range(1, len(chain)):
                self._parents[chain[j]] = chain[j - 1]

    def set_offset(self, offsets):
        self._offset = _f32(offsets)

    def get_offsets_joints(self, joints):
        _offsets = self._raw_offset.copy()
        for i in range(1, self._raw_offset.shape[0]):
            _offsets[i] = np.linalg.norm(joints[i] - joints[self._parents[i]]) * _offsets[i]
        self._offset = _offsets
        return _offsets

    def inverse_kinematics_np(self, joints, face_joint_idx, smooth_forward=False):
        l_hip, r_hip, sdr_r, sdr_l = face_joint_idx
        across1 = joints[:, r_hip] - joints[:, l_hip]
        across2 = joints[:, sdr_r] - joints[:, sdr_l]
        across = across1 + across2
        across = across / np.sqrt((across ** 2).sum(axis=-1))[:, np.newaxis]
        forward = np.cross(np.array([[0, 1, 0]]), across, axis=-1)
        if smooth_forward:
            forward = filters.gaussian_filter1d(forward, 20, axis=0, mode='nearest')
        forward = forward / np.sqrt((forward ** 2).sum(axis=-1))[..., np.newaxis]
        target = np.array([[0, 0, 1]]).repeat(len(forward), axis=0)
        root_quat = qbetween_np(forward, target)
        quat_params = np.zeros(joints.shape[:-1] + (4,))
        root_quat[0] = np.array([[1.0, 0.0, 0.0, 0.0]])
        quat_params[:, 0] = root_quat
        for chain in self._kinematic_tree:
            R = root_quat
            for j in range(len(chain) - 1):
                u = self._raw_offset_np[chain[j + 1]][np.newaxis, ...].repeat(len(joints), axis=0)
                v = joints[:, chain[j + 1]] - joints[:, chain[j]]
                v = v / np.sqrt((v ** 2).sum(axis=-1))[:, np.newaxis]
                rot_u_v = qbetween_np(u, v)
                R_loc = qmul_np(qinv_np(R), rot_u_v)
                quat_params[:, chain[j + 1], :] = R_loc
                R = qmul_np(R, R_loc)
        return quat_params

    def forward_kinematics_np(self, quat_params, root_pos, do_root_R=True):
        offsets = np.broadcast_to(self._offset, (quat_params.shape[0],) + self._offset.shape)
        joints = np.zeros(quat_params.shape[:-1] + (3,))
        joints[:, 0] = root_pos
        for chain in self._kinematic_tree:
            R = quat_params[:, 0]
            for i in range(1, len(chain)):
                R = qmul_np(R, quat_params[:, chain[i]])
                offset_vec = offsets[:, chain[i]]
                joints[:, chain[i]] = qrot_np(R, offset_vec) + joints[:, chain[i - 1]]
        return joints


# --- motion_representation.ipynb ----------------------------------------------------------
def uniform_skeleton(positions, target_offset):
    src_skel = Skeleton(t2m_raw_offsets, t2m_kinematic_chain)
    src_offset = src_skel.get_offsets_joints(positions[0])
    tgt_offset = target_offset
    src_leg_len = np.abs(src_offset[l_idx1]).max() + np.abs(src_offset[l_idx2]).max()
    tgt_leg_len = np.abs(tgt_offset[l_idx1]).max() + np.abs(tgt_offset[l_idx2]).max()
    scale_rt = tgt_leg_len / src_leg_len
    src_root_pos = positions[:, 0]
    tgt_root_pos = src_root_pos * scale_rt
    quat_params = src_skel.inverse_kinematics_np(positions, face_joint_indx)
    src_skel.set_offset(target_offset)
    return src_skel.forward_kinematics_np(quat_params, tgt_root_pos)


def process_file(positions, feet_thre, tgt_offsets):
    positions = uniform_skeleton(positions, tgt_offsets)
    floor_height = positions.min(axis=0).min(axis=0)[1]
    positions[:, :, 1] -= floor_height
    root_pos_init = positions[0]
    root_pose_init_xz = root_pos_init[0] * np.array([1, 0, 1])
    positions = positions - root_pose_init_xz
    r_hip, l_hip, sdr_r, sdr_l = face_joint_indx
    across1 = root_pos_init[r_hip] - root_pos_init[l_hip]
    across2 = root_pos_init[sdr_r] - root_pos_init[sdr_l]
    across = across1 + across2
    across = across / np.sqrt((across ** 2).sum(axis=-1))[..., np.newaxis]
    forward_init = np.cross(np.array([[0, 1, 0]]), across, axis=-1)
    forward_init = forward_init / np.sqrt((forward_init ** 2).sum(axis=-1))[..., np.newaxis]
    target = np.array([[0, 0, 1]])
    root_quat_init = qbetween_np(forward_init, target)
    root_quat_init = np.ones(positions.shape[:-1] + (4,)) * root_quat_init
    positions = qrot_np(root_quat_init, positions)
    global_positions = positions.copy()

    def foot_detect(positions, thres):
        velfactor = np.array([thres, thres])
        feet_l_x = (positions[1:, fid_l, 0] - positions[:-1, fid_l, 0]) ** 2
        feet_l_y = (positions[1:, fid_l, 1] - positions[:-1, fid_l, 1]) ** 2
        feet_l_z = (positions[1:, fid_l, 2] - positions[:-1, fid_l, 2]) ** 2
        feet_l = ((feet_l_x + feet_l_y + feet_l_z) < velfactor).astype(np.float64)
        feet_r_x = (positions[1:, fid_r, 0] - positions[:-1, fid_r, 0]) ** 2
        feet_r_y = (positions[1:, fid_r, 1] - positions[:-1, fid_r, 1]) ** 2
        feet_r_z = (positions[1:, fid_r, 2] - positions[:-1, fid_r, 2]) ** 2
        feet_r = ((feet_r_x + feet_r_y + feet_r_z) < velfactor).astype(np.float64)
        return feet_l, feet_r

    feet_l, feet_r = foot_detect(positions, feet_thre)

    def get_rifke(positions):
        positions[..., 0] -= positions[:, 0:1, 0]
        positions[..., 2] -= positions[:, 0:1, 2]
        return qrot_np(np.repeat(r_rot[:, None], positions.shape[1], axis=1), positions)

    def get_cont6d_params(positions):
        skel = Skeleton(t2m_raw_offsets, t2m_kinematic_chain)
        quat_params = skel.inverse_kinematics_np(positions, face_joint_indx, smooth_forward=True)
        cont_6d_params = quaternion_to_cont6d_np(quat_params)
        r_rot = quat_params[:, 0].copy()
        velocity = (positions[1:, 0] - positions[:-1, 0]).copy()
        velocity = qrot_np(r_rot[1:], velocity)
        r_velocity = qmul_np(r_rot[1:], qinv_np(r_rot[:-1]))
        return cont_6d_params, r_velocity, velocity, r_rot

    cont_6d_params, r_velocity, velocity, r_rot = get_cont6d_params(positions)
    positions = get_rifke(positions)
    root_y = positions[:, 0, 1:2]
    r_velocity = np.arcsin(r_velocity[:, 2:3])
    l_velocity = velocity[:, [0, 2]]
    root_data = np.concatenate([r_velocity, l_velocity, root_y[:-1]], axis=-1)
    rot_data = cont_6d_params[:, 1:].reshape(len(cont_6d_params), -1)
    ric_data = positions[:, 1:].reshape(len(positions), -1)
    local_vel = qrot_np(np.repeat(r_rot[:-1, None], global_positions.shape[1], axis=1),
                        global_positions[1:] - global_positions[:-1])
    local_vel = local_vel.reshape(len(local_vel), -1)
    data = root_data
    data = np.concatenate([data, ric_data[:-1]], axis=-1)
    data = np.concatenate([data, rot_data[:-1]], axis=-1)
    data = np.concatenate([data, local_vel], axis=-1)
    data = np.concatenate([data, feet_l, feet_r], axis=-1)
    return data, global_positions, positions, l_velocity


# --- driver --------------------------------------------------------------------------------
def load_reference():
    with open(os.path.join(REFERENCE, "features_from_joints.json")) as f:
        return json.load(f)


def check(doc):
    tgt = np.array(doc["tgt_offsets_float32"], dtype=np.float32)
    for case in doc["cases"]:
        joints = np.array(case["input_joints_float64"])
        data = process_file(joints, case["feet_thre"], tgt)[0]
        err = np.abs(data - np.array(case["expected"]["features"])).max()
        print(f"check {case['name']}: max |diff| vs reference features {err:.2e}")
        assert err < 1e-4, "the numpy port does not reproduce the reference"


def synthetic_walk(frames, rng):
    """A clip of `frames` frames: the first reference case's pose, walked and turned."""
    doc = load_reference()
    base = np.array(doc["cases"][0]["input_joints_float64"])
    idx = np.arange(frames) % len(base)
    clip = base[idx] + rng.normal(scale=1e-3, size=(frames, joints_num, 3))
    clip[:, :, 2] += 0.05 * np.arange(frames)[:, None]
    return clip


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--check", action="store_true", help="verify against the golden features first")
    args = parser.parse_args()
    doc = load_reference()
    if args.check:
        check(doc)
    tgt = np.array(doc["tgt_offsets_float32"], dtype=np.float32)
    clip = synthetic_walk(args.frames, np.random.default_rng(0))
    process_file(clip.copy(), 0.002, tgt)  # warm-up
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        process_file(clip.copy(), 0.002, tgt)
        times.append(time.perf_counter() - start)
    times = np.array(times)
    print(f"numpy process_file, {args.frames} frames: median {np.median(times) * 1e3:.3f} ms, "
          f"min {times.min() * 1e3:.3f} ms over {args.repeats} runs (numpy {np.__version__})")


if __name__ == "__main__":
    main()
