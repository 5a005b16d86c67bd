"""Joint motions (T, 22, 3, metres, float32 .npy) for scripts/check-blender.sh, made with numpy
alone (independent of semboost's kinematics):

  golden_<name>.npy   the target-skeleton positions of testdata/reference/humanml3d's
                      features_from_joints cases (HumanML3D's uniform_skeleton output)
  turn_180.npy        a walk in place turning through 200 degrees (rigid skeleton, SMPL-like girdles)
  random_smooth.npy   every joint turning by random slow sines, arms overhead (same skeleton)

usage: python3 scripts/bvh_cases.py OUT_DIR
"""
import json
import os
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
REF = os.path.join(ROOT, "testdata/reference/humanml3d")
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]


def rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def skeleton():
    const = json.load(open(os.path.join(REF, "constants.json")))
    o = np.array(const["tgt_offsets_float32"], dtype=float)
    # SMPL-like girdles: hips below and behind the pelvis, collars above spine3.
    o[1] = [0.058, -0.082, -0.017]
    o[2] = [-0.061, -0.089, -0.014]
    o[3] = [0.003, 0.11, -0.026]
    o[12] = [-0.002, 0.21, -0.034]
    o[13] = [0.081, 0.119, -0.02]
    o[14] = [-0.079, 0.115, -0.019]
    return o


def fk(local, root, offsets):
    T = len(root)
    world = np.zeros((T, 22, 3, 3))
    pos = np.zeros((T, 22, 3))
    for j in range(22):
        if j == 0:
            world[:, 0] = local[:, 0]
            pos[:, 0] = root
        else:
            p = PARENTS[j]
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ offsets[j]
    return pos


def turn_180(offsets, T=80):
    local = np.tile(np.eye(3), (T, 22, 1, 1))
    root = np.zeros((T, 3))
    for t in range(T):
        ph = 0.35 * t
        local[t, 0] = rot("y", np.radians(200.0 * t / (T - 1))) @ rot("x", 0.05 * np.sin(ph))
        local[t, 1] = rot("x", 0.5 * np.sin(ph))
        local[t, 2] = rot("x", -0.5 * np.sin(ph))
        local[t, 4] = rot("x", 0.4 * (1 + np.cos(ph)))
        local[t, 5] = rot("x", 0.4 * (1 - np.cos(ph)))
        local[t, 6] = rot("y", 0.2 * np.sin(ph))
        local[t, 16] = rot("z", 1.2)
        local[t, 17] = rot("z", -1.2)
        local[t, 18] = rot("y", 0.6)
        root[t] = [0.3, 0.93 + 0.02 * np.sin(ph), -0.2]
    return fk(local, root, offsets)


def random_smooth(offsets, seed=0, T=120):
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.2, 1.8, (22, 3))
    freq = rng.uniform(0.02, 0.12, (22, 3))
    phase = rng.uniform(0, 6.3, (22, 3))
    local = np.zeros((T, 22, 3, 3))
    for t in range(T):
        a = amp * np.sin(freq * t + phase)
        for j in range(22):
            local[t, j] = rot("z", a[j, 0]) @ rot("x", a[j, 1]) @ rot("y", a[j, 2])
    root = np.stack([0.01 * np.arange(T), 0.9 + 0.1 * np.sin(0.05 * np.arange(T)), np.zeros(T)], 1)
    return fk(local, root, offsets)


def main(out):
    os.makedirs(out, exist_ok=True)
    cases = json.load(open(os.path.join(REF, "features_from_joints.json")))["cases"]
    for case in cases:
        p = np.array(case["expected"]["uniform_skeleton_positions"], dtype=np.float32)
        np.save(os.path.join(out, f"golden_{case['name']}.npy"), p)
    offsets = skeleton()
    np.save(os.path.join(out, "turn_180.npy"), turn_180(offsets).astype(np.float32))
    np.save(os.path.join(out, "random_smooth.npy"), random_smooth(offsets).astype(np.float32))


main(sys.argv[1])
