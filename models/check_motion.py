#!/usr/bin/env python3
"""Numbers behind models/TRAINING.md's prompt table: what a generated motion does.

Usage: python3 models/check_motion.py [--checkpoint DIR] [--samples K] [--bin PATH] [--out DIR]

Generates each prompt of PROMPTS with `semboost generate` (50 DDIM steps, guidance 2.5 unless
--guidance, seed 0,
K samples per prompt) to .npy joints and prints, per prompt, the mean over the samples of:

- fwd:   root displacement along the initial facing (m; walking backwards is negative)
- yaw:   net change of the body heading (degrees; + = to the person's left, HumanML3D facing rule)
- rise:  root height peak above its median (m; a jump lifts the pelvis)
- air:   highest "lowest foot joint" over the clip (m; both feet off the floor in a jump)
- rwr/lwr: highest right / left wrist height relative to the head (m; > 0 = above the head)
- rwr_end: the same for the right wrist over the last third (where the README's wave is)

Joint indices are HumanML3D's (constants in shared/reference/humanml3d/constants.json).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

PROMPTS = [
    "a person walks forward",
    "a person walks backward",
    "a person turns left",
    "a person turns right",
    "a person turns around",
    "a person waves his right hand",
    "a person jumps",
    "a person walks forward, then turns left and waves",
]

ROOT, L_HIP, R_HIP, HEAD = 0, 1, 2, 15
L_SHOULDER, R_SHOULDER, L_WRIST, R_WRIST = 16, 17, 20, 21
FEET = [7, 8, 10, 11]
EDGE = 5  # frames averaged for the start / end heading


def heading(joints):
    """Yaw per frame (radians, unwrapped): forward = up × across, across = right − left."""
    across = (joints[:, R_HIP] - joints[:, L_HIP]) + (joints[:, R_SHOULDER] - joints[:, L_SHOULDER])
    fwd = np.cross(np.array([0.0, 1.0, 0.0]), across)
    return np.unwrap(np.arctan2(fwd[:, 0], fwd[:, 2]))


def measure(joints):
    yaw = heading(joints)
    psi0 = yaw[:EDGE].mean()
    f0 = np.array([np.sin(psi0), np.cos(psi0)])
    root = joints[:, ROOT]
    disp = root[-1, [0, 2]] - root[0, [0, 2]]
    head_y = joints[:, HEAD, 1]
    third = len(joints) * 2 // 3
    return {
        "fwd": float(disp @ f0),
        "yaw": float(np.degrees(yaw[-EDGE:].mean() - psi0)),
        "rise": float(root[:, 1].max() - np.median(root[:, 1])),
        "air": float(joints[:, FEET, 1].min(axis=1).max()),
        "rwr": float((joints[:, R_WRIST, 1] - head_y).max()),
        "lwr": float((joints[:, L_WRIST, 1] - head_y).max()),
        "rwr_end": float((joints[third:, R_WRIST, 1] - head_y[third:]).max()),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--samples", type=int, default=3)
    ap.add_argument("--bin", default=os.path.expanduser("~/.cache/semboost-target/debug/semboost"))
    ap.add_argument("--out", default=None, help="keep the .npy files here")
    ap.add_argument("--guidance", default="2.5")
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="semboost-check-")
    os.makedirs(out, exist_ok=True)
    prompts = os.path.join(out, "prompts.txt")
    with open(prompts, "w") as f:
        f.write("\n".join(PROMPTS) + "\n")
    cmd = [args.bin, "generate", "--prompts", prompts, "--num-samples", str(args.samples), "--guidance", args.guidance,
           "--out", os.path.join(out, "m.npy")]
    if args.checkpoint:
        cmd += ["--checkpoint", args.checkpoint]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    keys = ["fwd", "yaw", "rise", "air", "rwr", "lwr", "rwr_end"]
    print("| prompt | " + " | ".join(keys) + " |")
    print("|---|" + "---|" * len(keys))
    for p, text in enumerate(PROMPTS):
        rows = [measure(np.load(os.path.join(out, f"m_{p * args.samples + k}.npy")))
                for k in range(args.samples)]
        mean = {k: np.mean([r[k] for r in rows]) for k in keys}
        yaws = "/".join(f"{r['yaw']:.0f}" for r in rows)
        cells = [f"{mean[k]:.2f}" if k != "yaw" else f"{mean[k]:.0f} ({yaws})" for k in keys]
        print(f"| {text} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
