"""The classical insertion search from the impact points of recorded trials, for several search settings.

For each servo success of the given records.csv files (development seeds only: the settings are
chosen on them), the plug descends straight onto the board at the same offset from the target's
centre as the trial's first contact, then the search runs for `--seconds`. Prints, per setting,
inserted / searched, mean and largest time to insertion, and the largest search push; writes one
JSON line per setting to `--out`. Native MuJoCo, no vibration, `insertion.opening` as given.

    python benchmarks/insertion_search.py docs/results/insertion_dev64/records.csv \
        --set 'insertion.opening="plug"' --variant 'insertion.search="spiral"' ...
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from neurojax.experiments.closed_loop import spiking_actor
from neurojax.experiments.insertion_es import landing_cases
from robot import arm as rarm
from robot import insertion_phase
from robot.socketboard import SOCKETS


def run_variant(overrides: list[str], cases, seconds: float) -> dict:
    """Searches of one setting from every case's offset."""
    arm = rarm.make_arm(rarm.load_config(overrides=["insertion.enabled=true", *overrides]))
    still = lambda k: np.zeros((arm.spec.n_substeps, 3))  # noqa: E731
    centres = np.asarray(arm.socket_rects)[:, :2]
    actor = spiking_actor(arm.spec.insertion)
    res = []
    for target, contact, seed in cases:
        t = SOCKETS.index(target)
        rng = np.random.default_rng(seed)
        s, o = insertion_phase.descend_to_contact(arm, rarm.reset(arm, rng), contact, 0.005, 3000, still)
        r = insertion_phase.run_insertion(arm, s, o, t, seconds, rng, still, actor)
        res.append((target, float(np.hypot(*(contact - centres[t]))) * 1e3, r))
    ins = [r for _, _, r in res if r.inserted]
    times = [r.time_s for r in ins]
    return dict(set=overrides, n=len(res), inserted=len(ins),
                mean_time_s=float(np.mean(times)) if times else None,
                max_time_s=float(np.max(times)) if times else None,
                max_push_n=float(max(r.peak_force_n for _, _, r in res)),
                over_max_force=sum(r.peak_force_n > arm.spec.insertion.max_force for _, _, r in res),
                by_target={k: [sum(r.inserted for tt, _, r in res if tt == k), sum(tt == k for tt, _, _ in res)]
                           for k in SOCKETS},
                missed_offsets_mm=sorted(round(d, 1) for _, d, r in res if not r.inserted))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="+", type=Path, help="records.csv of development-seed trials")
    ap.add_argument("--set", nargs="*", default=[], help="overrides common to every variant")
    ap.add_argument("--variant", action="append", default=[],
                    help="one setting: space-separated KEY=VALUE overrides (repeat; none = the defaults)")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--limit", type=int, default=0, help="use only the first N servo successes (0: all)")
    ap.add_argument("--out", type=Path, default=None, help="append one JSON line per variant here")
    a = ap.parse_args()
    cases = landing_cases(a.records)
    cases = cases[:a.limit] if a.limit else cases
    for v in a.variant or [""]:
        t0 = time.perf_counter()
        r = run_variant([*a.set, *v.split()], cases, a.seconds)
        r["wall_s"] = round(time.perf_counter() - t0, 1)
        print(json.dumps(r), flush=True)
        if a.out:
            with open(a.out, "a") as f:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
