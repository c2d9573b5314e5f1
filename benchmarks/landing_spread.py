"""Where the servo successes of a `neurojax trials` folder touch down, per target, relative to the socket.

Offsets are the plug centre at contact minus the socket centre (mm, board x right, y up). A corner landing
is one outside the opening in both x and y, i.e. near a corner of the painted outline ring, where the
selective DNF's 3x3 peak settles on the densest events.

    python benchmarks/landing_spread.py docs/results/eval250_mjx [docs/results/eval250_mjx_tuned ...]
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from robot import arm as A
from robot.socketboard import SOCKETS


def spread(folder: Path, rects: dict[str, np.ndarray]) -> None:
    rows = list(csv.DictReader(open(folder / "records.csv")))
    print(f"{folder}: paper's-rule successes")
    print("  target       n  mean dx, dy (mm)   sd dx, dy (mm)   mean offset   corner landings")
    for target, (x, y, w, h) in rects.items():
        won = [r for r in rows if r["target"] == target and r["success"].lower() == "true"]
        if not won:
            print(f"  {target:<11}  0")
            continue
        d = np.array([[float(r["contact_x_mm"]) - x, float(r["contact_y_mm"]) - y] for r in won])
        corner = (np.abs(d[:, 0]) > w / 2) & (np.abs(d[:, 1]) > h / 2)
        off = np.hypot(d[:, 0], d[:, 1])
        print(f"  {target:<11} {len(won):2d}  {d[:, 0].mean():5.1f}, {d[:, 1].mean():5.1f}     "
              f"{d[:, 0].std():5.1f}, {d[:, 1].std():5.1f}      {off.mean():5.1f} mm      "
              f"{int(corner.sum())} / {len(won)} (offset {off[corner].mean() if corner.any() else 0:.1f} mm)")


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    arm = A.make_arm(A.load_config())
    rects = {n: np.asarray(r) * 1e3 for n, r in zip(SOCKETS, arm.socket_rects)}
    for folder in sys.argv[1:]:
        spread(Path(folder), rects)


if __name__ == "__main__":
    main()
