"""How far the reset's joint noise moves the camera: std of its position and mean/max tilt over N resets.

Usage: python benchmarks/home_noise.py [--q-noise-deg 0.25 1.0] [--n 64]
"""
from __future__ import annotations

import argparse
import json
import math

import jax
import numpy as np

from robot import arm as A


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--q-noise-deg", type=float, nargs="+", default=[0.25, 1.0])
    ap.add_argument("--n", type=int, default=64)
    a = ap.parse_args()
    for qn in a.q_noise_deg:
        arm = A.make_arm(A.load_config(overrides=[f"home.q_noise_deg={qn}"]))
        k0 = A.forward_kinematics(arm, arm.home_q)
        disp, tilt = [], []
        for s in range(a.n):
            k = A.forward_kinematics(arm, A.reset(arm, jax.random.PRNGKey(s)).qpos)
            disp.append((k.cam_pos - k0.cam_pos) * 1e3)
            cos = (np.trace(k0.cam_mat.T @ k.cam_mat) - 1) / 2
            tilt.append(math.degrees(math.acos(min(max(cos, -1.0), 1.0))))
        d = np.array(disp)
        print(json.dumps({"q_noise_deg": qn, "n": a.n, "cam_std_mm_xyz": d.std(0).round(2).tolist(),
                          "cam_max_xy_mm": float(np.abs(d[:, :2]).max().round(1)),
                          "tilt_mean_deg": round(float(np.mean(tilt)), 2), "tilt_max_deg": round(float(np.max(tilt)), 2)}))


if __name__ == "__main__":
    main()
