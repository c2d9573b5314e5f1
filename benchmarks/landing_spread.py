"""Where the servo successes of a `neurojax trials` folder touch down, per target, relative to the socket.

Offsets are the plug centre at contact minus the socket centre (mm, board x right, y up). Each landing is
over the opening, beside an edge (outside the opening in x or in y) or at a corner (outside in both: near
a corner of the painted outline ring, whose two edges give the densest events).

    python benchmarks/landing_spread.py docs/results/eval250_mjx [docs/results/eval250_mjx_tuned ...]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from neurojax.sweeps import store
from robot import arm as A
from robot.socketboard import SOCKETS


def mean(x: np.ndarray) -> str:
    return f"{x.mean():.1f} mm" if len(x) else "-"


def spread(folder: Path, rects: dict[str, np.ndarray]) -> None:
    rows = store.read_records(folder)
    if not rows:
        sys.exit(f"{folder}: no trial records (records.csv of a `neurojax trials` folder)")
    print(f"{folder}: paper's-rule successes")
    print("  target       n  mean dx, dy (mm)   sd dx, dy (mm)   mean offset   over the opening / "
          "beside an edge / at a corner (mean offset)")
    for target, (x, y, w, h) in rects.items():
        won = [r for r in rows if r["target"] == target and r["success"]]
        if not won:
            print(f"  {target:<11}  0")
            continue
        d = np.array([[r["contact_x_mm"] - x, r["contact_y_mm"] - y] for r in won])
        out = (np.abs(d) > np.array([w, h]) / 2).sum(1)   # axes in which the landing is outside the opening
        off = np.hypot(d[:, 0], d[:, 1])
        where = "   ".join(f"{int((out == k).sum()):2d} ({mean(off[out == k])})" for k in range(3))
        print(f"  {target:<11} {len(won):2d}  {d[:, 0].mean():5.1f}, {d[:, 1].mean():5.1f}     "
              f"{d[:, 0].std():5.1f}, {d[:, 1].std():5.1f}      {off.mean():5.1f} mm     {where}")


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    arm = A.make_arm(A.load_config())
    rects = {n: np.asarray(r) * 1e3 for n, r in zip(SOCKETS, arm.socket_rects)}
    for folder in sys.argv[1:]:
        spread(Path(folder), rects)


if __name__ == "__main__":
    main()
