#!/usr/bin/env python3
"""Golden of OmniControl's foot skating ratio (issue #40).

Runs `calculate_skating_ratio` from neu-vi/OmniControl
(data_loaders/humanml/utils/metrics.py, commit 76336a6) — copied below unchanged except that
the motions arrive as numpy (the reference calls `.detach().cpu().numpy()` on a torch tensor; a
shim gives numpy those methods) — on four synthetic motions and writes

  skating_motions.npy   (4, 60, 22, 3) float32 joints, metres, y up
  skating_golden.json   {"ratios": [4 floats]}

Usage: python3 testdata/control/make_skating_golden.py   (numpy, scipy)
"""
import json
import os

import numpy as np
from scipy.ndimage import uniform_filter1d

HERE = os.path.dirname(os.path.abspath(__file__))


class _Tensor(np.ndarray):
    def detach(self):
        return self

    def cpu(self):
        return self

    def numpy(self):
        return np.asarray(self)


# --- verbatim from OmniControl data_loaders/humanml/utils/metrics.py ---
def calculate_skating_ratio(motions):
    thresh_height = 0.05 # 10
    fps = 20.0
    thresh_vel = 0.50 # 20 cm /s 
    avg_window = 5 # frames

    batch_size = motions.shape[0]
    # 10 left, 11 right foot. XZ plane, y up
    # motions [bs, 22, 3, max_len]
    verts_feet = motions[:, [10, 11], :, :].detach().cpu().numpy()  # [bs, 2, 3, max_len]
    verts_feet_plane_vel = np.linalg.norm(verts_feet[:, :, [0, 2], 1:] - verts_feet[:, :, [0, 2], :-1],  axis=2) * fps  # [bs, 2, max_len-1]
    # [bs, 2, max_len-1]
    vel_avg = uniform_filter1d(verts_feet_plane_vel, axis=-1, size=avg_window, mode='constant', origin=0)

    verts_feet_height = verts_feet[:, :, 1, :]  # [bs, 2, max_len]
    # If feet touch ground in agjecent frames
    feet_contact = np.logical_and((verts_feet_height[:, :, :-1] < thresh_height), (verts_feet_height[:, :, 1:] < thresh_height))  # [bs, 2, max_len - 1]
    # skate velocity
    skate_vel = feet_contact * vel_avg

    # it must both skating in the current frame
    skating = np.logical_and(feet_contact, (verts_feet_plane_vel > thresh_vel))
    # and also skate in the windows of frames
    skating = np.logical_and(skating, (vel_avg > thresh_vel))

    # Both feet slide
    skating = np.logical_or(skating[:, 0, :], skating[:, 1, :]) # [bs, max_len -1]
    skating_ratio = np.sum(skating, axis=1) / skating.shape[1]
    
    return skating_ratio, skate_vel
# --- end of the reference ---


def motions():
    """Feet that walk (lifted while moving), slide (grounded while moving) and mix the two."""
    rng = np.random.default_rng(40)
    frames = 60
    out = np.zeros((4, frames, 22, 3), np.float32)
    t = np.arange(frames)
    for b in range(4):
        body = rng.normal(0.0, 0.3, (22, 3))
        body[:, 1] = np.abs(body[:, 1]) + 0.5
        out[b] = body[None]
        for k, foot in enumerate((10, 11)):
            phase = rng.uniform(0, 2 * np.pi)
            speed = rng.uniform(0.01, 0.06, frames)  # m per frame: 0.2 .. 1.2 m/s
            if b == 0:
                lift = np.maximum(0.0, np.sin(0.3 * t + phase + k * np.pi)) * 0.15
            elif b == 1:
                lift = np.zeros(frames)
            else:
                lift = np.maximum(0.0, np.sin(0.2 * t + phase)) * rng.uniform(0.02, 0.12)
            out[b, :, foot, 0] = np.cumsum(speed * np.cos(phase))
            out[b, :, foot, 2] = np.cumsum(speed * np.sin(phase))
            out[b, :, foot, 1] = 0.01 + lift
    return out


def main():
    m = motions()
    tensor = m.transpose(0, 2, 3, 1).view(_Tensor)  # [bs, 22, 3, T] as the reference takes it
    ratios, _ = calculate_skating_ratio(tensor)
    np.save(os.path.join(HERE, "skating_motions.npy"), m)
    with open(os.path.join(HERE, "skating_golden.json"), "w") as f:
        json.dump({"ratios": [float(r) for r in ratios]}, f, indent=1)
    print("ratios", ratios)


if __name__ == "__main__":
    main()
