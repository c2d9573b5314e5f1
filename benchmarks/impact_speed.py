"""The approach's impact against the descent speed: the contact step's push when the plug comes straight down
onto the board at each servo success's first-contact point of the given records (development seeds only).

Native MuJoCo, no vibration, the holed board of `--set`; per speed: the contact steps' mean, 95th percentile
and largest push, and how many go above `insertion.max_force`. Prints one JSON line per speed (and writes them
to `--out`).

    python benchmarks/impact_speed.py docs/results/classifier_inloop/seeds500000/records.csv \
        --set 'insertion.opening="plug"' --speeds 5 2.5 1
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from neurojax.experiments.insertion_es import landing_cases
from robot import arm as rarm
from robot import insertion_phase


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="+", type=Path)
    ap.add_argument("--set", nargs="*", default=[], help="robot config overrides")
    ap.add_argument("--speeds", nargs="+", type=float, default=[5.0, 2.5, 1.0], help="descent speeds (mm/s)")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    cases = landing_cases(a.records)
    arm = rarm.make_arm(rarm.load_config(overrides=["insertion.enabled=true", *a.set]))
    still = lambda k: np.zeros((arm.spec.n_substeps, 3))  # noqa: E731
    rows = []
    for v in a.speeds:
        t0, push = time.perf_counter(), []
        for _, xy, seed in cases:
            steps = int(0.2 / (v * 1e-3) / arm.spec.control_dt)  # 200 mm at v: always reaches the board
            _, o = insertion_phase.descend_to_contact(arm, rarm.reset(arm, np.random.default_rng(seed)), xy, v * 1e-3,
                                                      steps, still)
            push.append(float(o.push_max) if bool(o.contact) else float("nan"))
        p = np.asarray(push)
        row = {"speed_mm_s": v, "landings": len(p), "contacts": int(np.isfinite(p).sum()),
               "mean_n": float(np.nanmean(p)), "p95_n": float(np.nanpercentile(p, 95)), "max_n": float(np.nanmax(p)),
               "above_max_force": int((p > arm.spec.insertion.max_force).sum()), "set": a.set,
               "wall_s": time.perf_counter() - t0}
        rows.append(row)
        print(json.dumps(row), flush=True)
    if a.out:
        a.out.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
