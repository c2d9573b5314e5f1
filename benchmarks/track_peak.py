"""Does the selective peak follow a drifting scene during servoing? Home-pose events of one seed,
shifted by --velocity px/step from --start on, run through the pipeline with tracking off and on.

Usage: python benchmarks/track_peak.py [--seed 0] [--steps 400] [--start 80] [--velocity -0.08 -0.08]
Prints one JSON line per setting: the peak's centroid over the last 40 steps, where a peak that
followed its socket would be, and the distance between them (px of the 80x80 field).
"""
from __future__ import annotations

import argparse
import json

import jax
import numpy as np

from neurojax.paper import build_pipeline, load_config
from neurojax.experiments.drift import drift, follow_error
from neurojax.experiments.home_pose import load_rig, make_home_events, run_home


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--start", type=int, default=80, help="first drifting step (after EB2 onset)")
    ap.add_argument("--velocity", type=float, nargs=2, default=[-0.08, -0.08])
    ap.add_argument("--target", default="usb")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    cfg = load_config(None, a.set)
    ev = np.asarray(jax.jit(make_home_events(load_rig(cfg.run.scene)), static_argnums=1)(jax.random.PRNGKey(a.seed), a.steps))
    moving = drift(ev, a.start, tuple(a.velocity))
    for period in (0, cfg.tracking.period):
        pipe = build_pipeline(load_config(None, a.set + [f"tracking.period={period}"]), probes=("selective.s",))
        sel = run_home(pipe, moving, a.target)["selective.s"].reshape(a.steps, *ev.shape[1:])
        before, after, expect, err = follow_error(sel, a.start, tuple(a.velocity))
        print(json.dumps({"tracking_period": period, "seed": a.seed, "velocity": a.velocity,
                          "peak_before": None if before is None else before.round(1).tolist(),
                          "peak_end": None if after is None else after.round(1).tolist(),
                          "followed_would_be": None if expect is None else expect.round(1).tolist(),
                          "error_px": None if err is None else round(err, 1)}))


if __name__ == "__main__":
    main()
