#!/usr/bin/env python3
"""Regenerate the KIT-ML golden fixtures in this folder (see README.md).

    python3 testdata/kit/make_kit_goldens.py            # writes the .npy files next to this script
    python3 testdata/kit/make_kit_goldens.py --check    # recompute and compare with the files on disk

Every number in features_*.npy / recovered_*.npy / positions_*.npy comes from the reference code,
which lives verbatim in ./hml3d_ref/ (EricGuo5513/HumanML3D commit 9176e8f):
  hml3d_ref/common/quaternion.py     = HumanML3D common/quaternion.py
  hml3d_ref/common/skeleton.py       = HumanML3D common/skeleton.py (Skeleton, get_offsets_joints,
                                       inverse_kinematics_np, forward_kinematics_np)
  hml3d_ref/paramUtil.py             = HumanML3D paramUtil.py (kit_raw_offsets, kit_kinematic_chain)
  hml3d_ref/motion_representation.py = HumanML3D motion_representation.ipynb code cells 1-3
                                       (uniform_skeleton, process_file with foot_detect /
                                       get_rifke / get_cont6d_params, recover_from_ric)
This script only (a) makes the synthetic inputs and the example skeleton with its own numpy forward
kinematics, (b) sets the KIT-ML globals exactly as the KIT driver block of EricGuo5513/text-to-motion
scripts/motion_process.py does, and (c) calls process_file / recover_from_ric the way that driver does.
"""
import argparse
import os
import sys
import warnings

import numpy as np

sys.dont_write_bytecode = True  # keep hml3d_ref/ free of __pycache__

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "hml3d_ref"))

# Compatibility shim, not a change to the reference: common/quaternion.py runs
# `_FLOAT_EPS = np.finfo(np.float).eps` at import, and numpy >= 1.24 removed the `np.float` alias
# (it was exactly the builtin float). Restoring the alias keeps the reference file untouched.
if "float" not in np.__dict__:
    np.float = float
warnings.filterwarnings("ignore", category=DeprecationWarning)  # scipy.ndimage.filters namespace
warnings.filterwarnings("ignore", category=UserWarning)         # torch.cross without dim=

import torch  # noqa: E402

import motion_representation as mr  # noqa: E402  (HumanML3D notebook cells 1-3, verbatim)
from common.skeleton import Skeleton  # noqa: E402
from paramUtil import kit_raw_offsets, kit_kinematic_chain  # noqa: E402

# ---------------------------------------------------------------------------------------------
# KIT-ML parameters: EricGuo5513/text-to-motion scripts/motion_process.py, the second
# `if __name__ == "__main__":` block (example_id = "03950_gt"); GuyTevet/motion-diffusion-model
# data_loaders/humanml/scripts/motion_process.py has the same block. Copied verbatim:
#     # Lower legs
#     l_idx1, l_idx2 = 17, 18
#     # Right/Left foot
#     fid_r, fid_l = [14, 15], [19, 20]
#     # Face direction, r_hip, l_hip, sdr_r, sdr_l
#     face_joint_indx = [11, 16, 5, 8]
#     # l_hip, r_hip
#     r_hip, l_hip = 11, 16
#     joints_num = 21
#     n_raw_offsets = torch.from_numpy(kit_raw_offsets)
#     kinematic_chain = kit_kinematic_chain
#     ...
#     data, ground_positions, positions, l_velocity = process_file(source_data, 0.05)
# ---------------------------------------------------------------------------------------------
l_idx1, l_idx2 = 17, 18
fid_r, fid_l = [14, 15], [19, 20]
face_joint_indx = [11, 16, 5, 8]
r_hip, l_hip = 11, 16
joints_num = 21
n_raw_offsets = torch.from_numpy(kit_raw_offsets)
kinematic_chain = kit_kinematic_chain
FEET_THRE = 0.05  # process_file(source_data, 0.05); compared with squared per-frame displacement (mm^2)

for _name in ("l_idx1", "l_idx2", "fid_r", "fid_l", "face_joint_indx", "r_hip", "l_hip",
              "joints_num", "n_raw_offsets", "kinematic_chain"):
    setattr(mr, _name, globals()[_name])

FPS = 12.5
SEED = 20240541  # fixed; every random number below comes from this one generator

# MMM joint names of the 21 KIT-ML joints (KIT Motion-Language Dataset / MMM reference model).
JOINT_NAMES = ["root", "BP", "BT", "BLN", "BUN", "LS", "LE", "LW", "RS", "RE", "RW",
               "LH", "LK", "LA", "LMrot", "LF", "RH", "RK", "RA", "RMrot", "RF"]
PARENTS = [-1] * 21
for _chain in kit_kinematic_chain:
    for _a, _b in zip(_chain[:-1], _chain[1:]):
        PARENTS[_b] = _a

# ---------------------------------------------------------------------------------------------
# The example (target) skeleton. Rest bone vectors in mm, body facing +Z, Y up.
# Geometry follows what the released KIT-ML statistics show (motion-diffusion-model
# dataset/kit_mean.npy, the mean of KIT-ML new_joint_vecs): in the processed frame the body faces
# +Z (mean root z-velocity +16.6 mm/frame, toes ahead of ankles), joints 5-7 and 11-15 lie on the
# -X side and 8-10, 16-20 on the +X side (hips at x = -/+45 mm, knees -/+76, ankles -/+89, toes
# -/+108: the legs splay outwards), the root sits at mean height ~560 mm, the knees ~218 mm below
# the hips, the ankles ~217 mm below the knees and BUN ~244 mm above the root: KIT-ML's
# target body (clip 03950) is about 0.9-1.0 m tall in its "mm" (MMM-normalised), not 1.7 m.
# BODY_SCALE rescales the whole example skeleton (1.0 = KIT-ML-like, ~1.7/0.93 = a 1.7 m adult).
# ---------------------------------------------------------------------------------------------
BODY_SCALE = 1.0
REST_M_SIDE = {  # bone vector parent -> joint, for the -X side; the +X side mirrors x
    5: (-96.0, -6.0, -4.0),    # BLN -> LS (shoulder girdle)
    6: (-14.0, -136.0, -6.0),  # LS  -> LE (upper arm)
    7: (18.0, -110.0, 10.0),   # LE  -> LW (forearm)
    11: (-45.0, -6.0, 3.0),    # root -> LH (hip)
    12: (-28.0, -227.0, 0.0),  # LH  -> LK (thigh)
    13: (-12.0, -225.0, 0.0),  # LK  -> LA (shank)
    14: (-4.0, -24.0, 18.0),   # LA  -> LMrot (foot)
    15: (-14.0, -10.0, 46.0),  # LMrot -> LF (toes)
}
REST_SPINE = {
    1: (0.0, 77.0, 5.0),     # root -> BP
    2: (0.0, 108.0, -8.0),   # BP  -> BT
    3: (0.0, 42.0, 8.0),     # BT  -> BLN
    4: (0.0, 27.0, 13.0),    # BLN -> BUN
}
MIRROR = {5: 8, 6: 9, 7: 10, 11: 16, 12: 17, 13: 18, 14: 19, 15: 20}


def rest_offsets(scale=None):
    """(21, 3) rest bone vectors; scale: dict joint -> factor on that bone (default 1)."""
    off = np.zeros((21, 3))
    for j, v in REST_SPINE.items():
        off[j] = v
    for j, v in REST_M_SIDE.items():
        off[j] = v
        off[MIRROR[j]] = (-v[0], v[1], v[2])
    off *= BODY_SCALE
    if scale:
        for j, s in scale.items():
            off[j] *= s
    return off


# ----------------------------- own numpy forward kinematics ---------------------------------
def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def fk(local_rot, offsets, root_pos):
    """local_rot (21,3,3): rotation at joint j (applied to its child bones), offsets (21,3) rest
    bone vectors parent->j, root_pos (3,). Returns joint positions (21,3) and global rotations."""
    glob = np.zeros((21, 3, 3))
    pos = np.zeros((21, 3))
    glob[0] = local_rot[0]
    pos[0] = root_pos
    for j in range(1, 21):  # parents always have smaller indices in the KIT tree
        p = PARENTS[j]
        pos[j] = pos[p] + glob[p] @ offsets[j]
        glob[j] = glob[p] @ local_rot[j]
    return pos, glob


def smooth_noise(rng, T, amp, fmin=0.15, fmax=0.9, n=3):
    """Sum of n random sinusoids (frequency in Hz), amplitude amp (radians or unitless)."""
    t = np.arange(T) / FPS
    out = np.zeros(T)
    for _ in range(n):
        f = rng.uniform(fmin, fmax)
        out += rng.uniform(0.4, 1.0) * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return amp * out / n


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


# Knee flexion and toe pitch are exactly zero within EDGE of both ends of every swing and stance
# phase. A stance switch happens on the first frame past touch-down (at most one phase step,
# <= 0.56 rad = 0.18 of a phase, after it), so at every switch both legs are straight at mirrored
# hip angles and both flat feet are at the same height: the floor does not drift from step to step.
EDGE = 0.2


def window_bump(prog, end=1 - EDGE):
    """sin^2 bump over [EDGE, end] of a phase, exactly 0 outside it."""
    x = np.clip((prog - EDGE) / (end - EDGE), 0.0, 1.0)
    return np.sin(np.pi * x) ** 2


# The swing knee is straight again by SWING_KNEE_END of the swing: a bent knee on a leg that is
# already ahead of the body brings the shank closer to vertical and would push the foot below the
# floor just before touch-down.
SWING_KNEE_END = 0.62


def make_walk(rng, T, offsets, yaw0, turn, start_xz, n_stand=0, period=14.0, hip_amp_deg=22.0):
    """A walk made by forward kinematics: sinusoidal hip flexion, swing-knee flexion, a stance
    foot kept exactly planted (the root translation is solved from the stance ankle), a root yaw
    that turns smoothly by `turn` radians, smooth random rotations on spine, shoulders and arms.
    The first n_stand frames stand still (every joint static)."""
    t = np.arange(T)
    walk = smoothstep((t - n_stand) / 6.0) if n_stand else np.ones(T)   # gait amplitude ramp
    move = (t >= n_stand).astype(float) * walk                          # noise mask
    dphi = 2 * np.pi / period * (1.0 + smooth_noise(rng, T, 0.12))
    dphi[:n_stand] = 0.0
    phi = np.concatenate([[rng.uniform(0, 2 * np.pi) if not n_stand else 0.0],
                          np.zeros(T - 1)])
    for i in range(1, T):
        phi[i] = phi[i - 1] + 0.5 * (dphi[i - 1] + dphi[i])
    assert np.diff(phi).max() / np.pi < EDGE  # a switch frame is always within EDGE of touch-down
    hip_amp = np.deg2rad(hip_amp_deg) * (1.0 + smooth_noise(rng, T, 0.25)) * walk
    yaw = yaw0 + turn * smoothstep((t - n_stand) / max(T - n_stand - 1, 1)) \
        + smooth_noise(rng, T, np.deg2rad(3.0)) * move
    knee_stance = np.deg2rad(7.0) + smooth_noise(rng, T, np.deg2rad(2.0)) * move
    knee_swing = np.deg2rad(52.0) * walk
    toe_up = np.deg2rad(12.0)
    spine_noise = [[smooth_noise(rng, T, np.deg2rad(a)) * move for a in (5.0, 3.0, 4.0)]
                   for _ in range(3)]          # joints 1, 2, 3: pitch, roll, twist
    arm_abd = [np.deg2rad(9.0) + smooth_noise(rng, T, np.deg2rad(4.0)) * move for _ in range(2)]
    elbow = [np.deg2rad(22.0) + smooth_noise(rng, T, np.deg2rad(10.0)) * move for _ in range(2)]

    legs = {"m": (11, 12, 13), "p": (16, 17, 18)}
    sign = {"m": 1.0, "p": -1.0}            # hip flexion = sign * hip_amp * sin(phi)

    def leg_phase(side, i):
        """(swinging, progress 0..1 through the current swing or stance phase)."""
        theta = phi[i] if side == "m" else phi[i] + np.pi
        u = (theta + np.pi / 2) % (2 * np.pi)       # swing for u in [0, pi), stance after
        return (u < np.pi), (u / np.pi if u < np.pi else (u - np.pi) / np.pi)

    def stance_of(i):
        # side m swings while its hip flexion increases (cos(phi) > 0), else it is the stance leg
        if walk[i] == 0.0:
            return "p"
        return "m" if np.cos(phi[i]) < 0 else "p"

    positions = np.zeros((T, 21, 3))
    plant = {}          # side -> (ankle world position, foot global rotation)
    liftoff_yaw = {"m": yaw[0], "p": yaw[0]}
    root = np.array([start_xz[0], 0.0, start_xz[1]])
    prev_stance = None
    for i in range(T):
        st = stance_of(i)
        switch = prev_stance is not None and st != prev_stance
        if switch:  # the old stance foot still holds frame i and lifts off after it
            g_old = plant[prev_stance][1]
            liftoff_yaw[prev_stance] = np.arctan2(g_old[0, 2], g_old[2, 2])
        R = np.tile(np.eye(3), (21, 1, 1))
        R[0] = ry(yaw[i])
        for k, j in enumerate((1, 2, 3)):
            p_, r_, w_ = (spine_noise[k][0][i], spine_noise[k][1][i], spine_noise[k][2][i])
            R[j] = ry(w_) @ rx(p_) @ rz(r_)
        for side in ("m", "p"):
            hip, knee, ankle = legs[side]
            flex = sign[side] * hip_amp[i] * np.sin(phi[i])
            R[hip] = rx(-flex)
            swinging, prog = leg_phase(side, i)
            if walk[i] == 0.0:
                kappa = 0.0
            elif side == st:
                kappa = walk[i] * knee_stance[i] * window_bump(prog)
            else:
                kappa = knee_swing[i] * window_bump(prog, SWING_KNEE_END)
                if not swinging:  # the old stance leg at its lift-off frame
                    kappa = 0.0
            R[knee] = rx(kappa)
        for k, (sh, el) in enumerate(((5, 6), (8, 9))):
            leg_side = "p" if k == 0 else "m"          # arms swing with the opposite leg
            a_flex = 0.6 * sign[leg_side] * hip_amp[i] * np.sin(phi[i])
            abd = -arm_abd[k][i] if k == 0 else arm_abd[k][i]
            R[sh] = rx(-a_flex) @ rz(abd)
            R[el] = rx(-elbow[k][i])
        # feet: stance foot keeps its planted global rotation; swing foot pitches toes up and
        # turns from its lift-off yaw to the body yaw, flat at lift-off and touch-down.
        pos0, glob0 = fk(R, offsets, np.zeros(3))
        for side in ("m", "p"):
            hip, knee, ankle = legs[side]
            if side in plant:          # planted (the stance foot, or the old one at a switch)
                g_foot = plant[side][1]
            elif side == st:
                g_foot = ry(yaw[i])
            else:
                _, prog = leg_phase(side, i)
                w = smoothstep((prog - EDGE) / (1 - 2 * EDGE))
                fy = (1 - w) * liftoff_yaw[side] + w * yaw[i]
                g_foot = ry(fy) @ rx(-toe_up * window_bump(prog) * walk[i])
            R[ankle] = glob0[knee].T @ g_foot
        pos0, glob0 = fk(R, offsets, np.zeros(3))
        st_ankle = legs[st][2]
        if switch:
            # touch-down of `st` at frame i: the old stance foot still holds frame i
            old = prev_stance
            root = plant[old][0] - pos0[legs[old][2]]
            del plant[old]
            plant[st] = (root + pos0[st_ankle], glob0[st_ankle])
        elif st in plant:
            root = plant[st][0] - pos0[st_ankle]
        else:
            plant[st] = (root + pos0[st_ankle], glob0[st_ankle])
        positions[i] = pos0 + root
        prev_stance = st
    # put the lowest point of frame 0 at a small height, so the floor shift is exercised
    positions[:, :, 1] -= positions[0, :, 1].min() - 11.0
    return positions


def make_inputs():
    rng = np.random.default_rng(SEED)
    # Example skeleton: frame 0 of a short synthetic standing clip on the target bone lengths.
    tgt_rest = rest_offsets()
    stand = make_walk(rng, 8, tgt_rest, yaw0=np.deg2rad(-20.0), turn=0.0,
                      start_xz=(310.0, -145.0), n_stand=8)
    example = stand[:1].astype(np.float32)                         # (1, 21, 3)
    clips = {
        # same bone lengths as the example skeleton: uniform_skeleton's scale is 1 and the planted
        # feet stay planted through retargeting, so foot contacts fire during stance
        "walk_turn": make_walk(rng, 56, tgt_rest, yaw0=np.deg2rad(37.0), turn=np.deg2rad(90.0),
                               start_xz=(1200.0, -800.0), period=14.0),
        # every bone 1.12x longer: scale_rt = 1/1.12, contacts still survive (uniform scaling)
        "walk_turn_scaled": make_walk(rng, 44, rest_offsets({j: 1.12 for j in range(1, 21)}),
                                      yaw0=np.deg2rad(-115.0), turn=np.deg2rad(-70.0),
                                      start_xz=(-2300.0, 450.0), period=12.5, hip_amp_deg=24.0),
        # other proportions (legs 1.07x, arms and shoulders longer, trunk shorter, head longer):
        # retargeting changes the body's shape. The legs scale uniformly so planted feet stay
        # planted (with non-uniform leg scaling a planted foot slides by 0.03-0.3 mm^2 per frame
        # after retargeting, too close to the 0.05 threshold for a stable golden). Starts with 8
        # frames of standing still, then ramps into a walk.
        "stand_walk_proportions": make_walk(
            rng, 36, rest_offsets({**{j: 1.07 for j in range(11, 21)},
                                   5: 1.1, 8: 1.1, 6: 1.15, 9: 1.15, 7: 1.12, 10: 1.12,
                                   1: 0.9, 2: 0.9, 3: 0.9, 4: 1.2}),
            yaw0=np.deg2rad(160.0), turn=np.deg2rad(40.0), start_xz=(80.0, 2600.0), n_stand=8,
            period=15.0, hip_amp_deg=20.0),
    }
    return example, {k: v.astype(np.float32) for k, v in clips.items()}


def foot_sqdisp(gp):
    """Squared per-frame displacement of the foot joints, as foot_detect computes it."""
    d = ((gp[1:] - gp[:-1]) ** 2).sum(-1)
    return d[:, fid_l], d[:, fid_r]


def run_reference(example_path, input_path):
    # --- as in the KIT driver block of text-to-motion scripts/motion_process.py ---
    example_data = np.load(example_path)
    example_data = example_data.reshape(len(example_data), -1, 3)
    example_data = torch.from_numpy(example_data)
    tgt_skel = Skeleton(n_raw_offsets, kinematic_chain, 'cpu')
    tgt_offsets = tgt_skel.get_offsets_joints(example_data[0])
    mr.tgt_offsets = tgt_offsets
    source_data = np.load(input_path)[:, :joints_num]
    data, ground_positions, positions, l_velocity = mr.process_file(source_data, FEET_THRE)
    rec_ric_data = mr.recover_from_ric(torch.from_numpy(data).unsqueeze(0).float(), joints_num)
    rec = rec_ric_data.squeeze().numpy()
    # --- the unbatched call must agree (the Rust side may call it that way) ---
    rec2 = mr.recover_from_ric(torch.from_numpy(data).float(), joints_num).numpy()
    assert np.array_equal(rec, rec2)
    # uniform_skeleton alone (process_file calls it first): its bone lengths must be the target's
    uni = mr.uniform_skeleton(source_data.copy(), tgt_offsets)
    for j in range(1, joints_num):
        bone = np.linalg.norm(uni[:, j] - uni[:, tgt_skel.parents()[j]], axis=-1)
        assert np.allclose(bone, np.linalg.norm(tgt_offsets[j].numpy()), atol=1e-2), j
    return tgt_offsets.numpy(), data, ground_positions, rec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true",
                    help="recompute everything and compare with the files on disk")
    args = ap.parse_args()
    if args.check:
        import tempfile
        with tempfile.TemporaryDirectory(prefix="kit_goldens_") as tmp:
            generate(tmp, check=True)
    else:
        generate(HERE, check=False)


def generate(out_dir, check):
    example, clips = make_inputs()
    np.save(os.path.join(out_dir, "example_skeleton.npy"), example)
    ex_path = os.path.join(out_dir, "example_skeleton.npy")
    report = []
    tgt = None
    for name, pos in clips.items():
        assert pos.shape[1:] == (21, 3) and 30 <= len(pos) <= 60 and pos.dtype == np.float32
        in_path = os.path.join(out_dir, f"input_{name}.npy")
        np.save(in_path, pos)
        tgt, data, gp, rec = run_reference(ex_path, in_path)
        T = len(pos)
        assert data.shape == (T - 1, 251), data.shape
        assert np.isfinite(data).all() and np.isfinite(rec).all()
        assert rec.shape == (T - 1, 21, 3) and gp.shape == (T, 21, 3)
        features = data.astype(np.float32)
        assert np.array_equal(features, data), "process_file output is float32 already"
        np.save(os.path.join(out_dir, f"features_{name}.npy"), features)
        np.save(os.path.join(out_dir, f"recovered_{name}.npy"), rec.astype(np.float32))
        np.save(os.path.join(out_dir, f"positions_{name}.npy"), gp.astype(np.float32))
        err = np.abs(rec - gp[:-1]).max()
        sq_l, sq_r = foot_sqdisp(gp)
        sq = np.concatenate([sq_l, sq_r], axis=1)
        contacts = data[:, 247:]
        assert np.array_equal(contacts, (sq < FEET_THRE).astype(np.float32))
        # distance of every squared displacement from the threshold, as a factor (robustness of
        # the golden contacts against float differences)
        margin = np.exp(np.abs(np.log(np.maximum(sq, 1e-30) / FEET_THRE))).min()
        src_len = np.linalg.norm(pos[0, 17] - pos[0, 16]) + np.linalg.norm(pos[0, 18] - pos[0, 17])
        tgt_len = np.abs(tgt[17]).max() + np.abs(tgt[18]).max()
        root_xz = gp[:, 0, [0, 2]]
        path = np.linalg.norm(np.diff(root_xz, axis=0), axis=1).sum()
        lowest = gp[:, :, 1].min(axis=1)
        report.append(dict(
            name=name, T=T, features=features.shape, max_roundtrip_mm=float(err),
            contacts_per_column=contacts.sum(0).astype(int).tolist(),
            contact_margin_factor=float(margin),
            scale_rt=float(tgt_len / src_len), root_path_mm=float(path),
            root_y_range_mm=(float(gp[:, 0, 1].min()), float(gp[:, 0, 1].max())),
            frames_touching_floor=int((lowest < 1.0).sum()),
            # feature 0 is arcsin of the y part of the root's per-frame quaternion step (half the
            # angle): the root rotation angle changes by 2 * sum(feature 0) over the clip
            root_rot_change_deg=float(np.rad2deg(2 * data[:, 0].sum())),
        ))
        # a 10x margin keeps the goldens' contacts stable across float32/float64 ports
    height = example[0, :, 1].max() - example[0, :, 1].min()
    print(f"example skeleton: frame-0 height (lowest joint to BUN) {height:.1f} mm")
    print("tgt_offsets (mm):")
    for j in range(21):
        print(f"  {j:2d} {JOINT_NAMES[j]:6s} {tgt[j].tolist()}")
    for r in report:
        print(r)
    for r in report:
        # a 10x margin keeps the goldens' contacts stable across float32/float64 ports
        assert r["contact_margin_factor"] > 10.0, r
        assert r["max_roundtrip_mm"] < 1e-2, r
    if check:
        bad = 0
        for f in sorted(os.listdir(out_dir)):
            a = np.load(os.path.join(out_dir, f))
            b = np.load(os.path.join(HERE, f))
            same = a.shape == b.shape and a.dtype == b.dtype
            d = float(np.abs(a.astype(np.float64) - b).max()) if same else float("inf")
            print(f"{f}: max |new - stored| = {d:.3g}")
            bad += not (d <= 1e-3)
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
