"""Draws docs/img/insertion_search.png: one classical insertion search after contact (native MuJoCo).

The plug descends 2 mm beside the Ethernet hole in x and y (development seed 424242 + 2, as in
tests/test_insertion.py), lands on the board, and the force-bounded search moves it until it drops
in. Left: the tip's xy path over the hole (opening plus clearance), the plug's footprint (dashed) at
the impact and at the end; right: the tip's height over time.

    python docs/insertion_figure.py
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from robot import arm as rarm  # noqa: E402
from robot import insertion_phase  # noqa: E402
from robot.socketboard import SOCKETS  # noqa: E402

SEED, OFFSET = 424242 + 2, (0.002, 0.002)


def main(out: Path = Path(__file__).parent / "img" / "insertion_search.png") -> None:
    arm_cfg = rarm.load_config(overrides=["insertion.enabled=true"])
    arm = rarm.make_arm(arm_cfg)
    eth = SOCKETS.index("ethernet")
    hole = np.array(arm.spec.holes[eth])
    rng = np.random.default_rng(SEED)
    still = lambda k: np.zeros((arm.spec.n_substeps, 3))  # noqa: E731
    s, o = insertion_phase.descend_to_contact(arm, rarm.reset(arm, rng), hole[:2] + OFFSET, 0.005, 3000, still)
    impact = np.asarray(o.tip_pos, float)
    r = insertion_phase.run_insertion(arm, s, o, eth, 30.0, rng, still)
    tip = np.vstack([impact[None], r.tip]) * 1e3
    t = np.arange(len(tip)) * arm.spec.control_dt
    cx, cy, sx, sy = hole * 1e3
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2), dpi=120, gridspec_kw={"width_ratios": [1, 1.4]})
    a.add_patch(plt.Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, fc="0.9", ec="k", lw=0.8))
    fy, fx = (1e3 * v for v in arm_cfg.tool.plug_size[:2])   # plug footprint: size[0] along y (the camera offset)
    for p, col in ((tip[0], "tab:red"), (tip[-1], "tab:green")):
        a.add_patch(plt.Rectangle((p[0] - fx / 2, p[1] - fy / 2), fx, fy, fill=False, ec=col, lw=0.7, ls="--"))
    a.plot(tip[:, 0], tip[:, 1], "-", color="tab:blue", lw=0.8)
    a.plot(*tip[0, :2], "o", color="tab:red", ms=5, label="impact")
    a.plot(*tip[-1, :2], "s", color="tab:green", ms=5, label="end")
    a.set_aspect("equal")
    a.autoscale_view()
    a.set_xlabel("x (mm)")
    a.set_ylabel("y (mm)")
    a.set_title(f"tip path over the Ethernet hole ({sx:.1f} x {sy:.1f} mm)", fontsize=9)
    a.legend(fontsize=8, loc="upper right")
    b.plot(t, tip[:, 2], color="tab:blue", lw=0.9)
    b.axhline(0, color="0.4", lw=0.6)
    b.axhline(-arm.spec.insertion.insert_depth * 1e3, color="tab:green", lw=0.6, ls="--")
    b.text(t[-1], -arm.spec.insertion.insert_depth * 1e3 + 0.3, "inserted below this", fontsize=7, ha="right")
    b.set_xlabel("time since contact (s)")
    b.set_ylabel("tip height above the board (mm)")
    state = f"inserted after {r.time_s:.1f} s" if r.inserted else "not inserted in 30 s"
    b.set_title(f"{state}; peak push {r.peak_force_n:.1f} N (limit {arm.spec.insertion.max_force:.0f} N)", fontsize=9)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, bbox_inches="tight")
    print(f"wrote {out}: {state}")


if __name__ == "__main__":
    main()
