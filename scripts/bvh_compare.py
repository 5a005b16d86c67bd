"""Largest joint error between Blender's reading of a BVH (scripts/blender_bvh.py `read`, file
units) and joints (T, 22, 3) .npy in metres. Bones are matched by HumanML3D joint name.

usage: python3 scripts/bvh_compare.py LABEL BLENDER.json JOINTS.npy [METRES_PER_FILE_UNIT]
"""
import json
import os
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
NAMES = json.load(open(os.path.join(ROOT, "testdata/reference/humanml3d/constants.json")))[
    "joint_names"
]

label, blender_json, joints_npy = sys.argv[1:4]
scale = float(sys.argv[4]) if len(sys.argv) > 4 else 0.01
got = json.load(open(blender_json))
index = [got["names"].index(n) for n in NAMES]
b = np.array(got["positions"])[:, index] * scale
ref = np.load(joints_npy)
if b.shape != ref.shape:
    sys.exit(f"{label}: Blender has {b.shape}, {joints_npy} has {ref.shape}")
err = np.linalg.norm(b - ref, axis=-1)
t, j = np.unravel_index(err.argmax(), err.shape)
print(
    f"{label:28s} {len(ref):4d} frames  largest {err.max() * 1e3:8.3f} mm ({NAMES[j]}, frame {t})"
    f"  mean {err.mean() * 1e3:7.3f} mm"
)
