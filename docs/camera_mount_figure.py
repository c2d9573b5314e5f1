"""Draws docs/img/camera_mount.png: the eye-in-hand mount at the home pose, side view (world y-z).

The peg, plug and camera come from the arm's forward kinematics and `[tool]` of configs/robot.toml;
the field of view from the camera config. The dashed ray shows why the offset is the minimum: the
frustum's edge passes just outside the plug tip's corner.

    python docs/camera_mount_figure.py
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neurojax.experiments.home_pose import RIGS, load_rig  # noqa: E402
from robot import arm as rarm  # noqa: E402
from robot import mjcf  # noqa: E402


def main(out: Path = Path(__file__).parent / "img" / "camera_mount.png") -> None:
    rig = load_rig(RIGS["full"])
    cfg = rarm.load_config()
    arm = rarm.make_arm(cfg, rig)
    k = rarm.forward_kinematics(arm, arm.home_q)
    tool, cam = cfg.tool, mjcf.arm_camera(rig)
    mm = lambda v: 1e3 * np.asarray(v)  # noqa: E731
    fy, fz = mm(k.flange_pos[1:])
    ly, lz = mm(k.cam_pos[1:])
    ty, tz = mm(k.tip_pos[1:])
    half = math.tan(math.radians(mjcf.vfov_deg(cam)) / 2)
    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=120)
    ax.axhline(0, color="0.3", lw=2)
    ax.text(-55, -6, "socketboard (z = 0)", fontsize=8, color="0.3")
    z = fz - mm(tool.plate_thickness)
    ax.add_patch(plt.Rectangle((fy - 30, z), 60, mm(tool.plate_thickness), fc="0.75", ec="k", lw=0.6))
    z -= mm(tool.ft_thickness)
    r = mm(tool.ft_radius)
    ax.add_patch(plt.Rectangle((fy - r, z), 2 * r, mm(tool.ft_thickness), fc="tab:orange", ec="k", lw=0.6))
    ax.text(fy, z + mm(tool.ft_thickness) / 2, "FT sensor", fontsize=8, ha="center", va="center")
    z -= mm(tool.peg_length)
    pr = mm(tool.peg_radius)
    ax.add_patch(plt.Rectangle((fy - pr, z), 2 * pr, mm(tool.peg_length), fc="0.6", ec="k", lw=0.6))
    pw = mm(tool.plug_size[0]) / 2
    ax.add_patch(plt.Rectangle((ty - pw, tz), 2 * pw, mm(tool.plug_size[2]), fc="tab:blue", ec="k", lw=0.6))
    ax.text(ty - pw - 2, tz + 5, "plug", fontsize=8, ha="right", color="tab:blue")
    hw, hh = mm(tool.camera_housing[1]) / 2, mm(tool.camera_housing[2])
    ax.add_patch(plt.Rectangle((ly - hw, lz), 2 * hw, hh, fc="tab:green", ec="k", lw=0.6))
    ax.text(ly + hw + 2, lz + hh / 2, "DVS camera", fontsize=8, color="tab:green", va="center")
    for s in (-1, 1):
        ax.plot([ly, ly + s * half * lz], [lz, 0], color="tab:green", lw=0.8)
    ax.plot([ly, ty + pw], [lz, lz - (ly - (ty + pw)) / half], "k--", lw=0.6)  # frustum edge past the plug corner
    ax.plot([fy, fy], [tz - 5, fz + 5], "k-.", lw=0.4)
    ax.annotate("", xy=(fy, 40), xytext=(ly, 40), arrowprops=dict(arrowstyle="<->", lw=0.6))
    ax.plot([ly, ly], [40, lz], "k:", lw=0.4)
    ax.text((fy + ly) / 2, 30, f"offset {ly - fy:.2f} mm\n(minimum {1e3 * mjcf.min_camera_offset(tool, cam):.2f}\n+ margin)",
            fontsize=7, ha="center", va="top")
    for x, z0, label in ((ly + 25, tz, f"lens {lz - tz:.0f} mm\nabove the tip"),
                         (ly + 62, 0, f"lens {lz:.0f} mm\nabove the board")):
        ax.annotate("", xy=(x, lz), xytext=(x, z0), arrowprops=dict(arrowstyle="<->", lw=0.6))
        ax.plot([ly + hw, x], [lz, lz], "k:", lw=0.4)
        ax.text(x + 2, (lz + z0) / 2, label, fontsize=8, va="center")
    ax.text(10, -14, f"vertical field of view {mjcf.vfov_deg(cam):.1f} deg: the view spans "
            f"{2 * half * lz:.0f} mm of the board in y", fontsize=8, ha="center")
    ax.set_xlim(-65, 115)
    ax.set_ylim(-20, fz + 10)
    ax.set_aspect("equal")
    ax.set_xlabel("world y (mm)")
    ax.set_ylabel("world z (mm)")
    ax.set_title("eye-in-hand mount at the home pose (side view)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
