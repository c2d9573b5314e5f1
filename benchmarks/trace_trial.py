"""Trace one closed-loop trial: every 100 steps the plug tip, the actor's spikes per direction and
the selective peak's centroid, to see whether the peak follows its socket while the arm moves.

Usage: python benchmarks/trace_trial.py --seed 5 --target usb [--rig full] [--set KEY=VALUE ...]
(native backend; `--set tracking.period=0` shows the paper's frozen peak).
"""
from __future__ import annotations

import argparse

from neurojax.experiments import trials as cmd
from neurojax.experiments.drift import centroid
from neurojax.experiments import closed_loop as trial


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--target", default="usb")
    ap.add_argument("--rig", choices=["cpu", "full"], default="full")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--set", action="extend", nargs="+", default=[])
    a = ap.parse_args()
    args = cmd.TrialsConfig(backend="native", rig=a.rig, time_limit_s=a.time_limit, overrides=cmd.Overrides.route(a.set))
    env, _ = cmd.build_env(args)
    log = trial.run_native(env, [a.seed], [a.target])
    rec = trial.record(env, log, 0, a.target)
    n = rec["steps"]
    sp = trial.unpack(env, log.packed[0, :n])
    print({k: rec[k] for k in ("visited", "classifications", "eb2_onset_step", "contact", "success", "offset_mm")})
    act, sel = sp["actor"].reshape(n, -1), sp["selective"].reshape(n, *env.labels.shape)
    print("step  tip (mm)  actor [-z,-y,+y,+x,-x]  peak centroid (row, col)")
    for t in range(0, n, 100):
        c = centroid(sel[t:t + 100])
        print(t, (log.tip[0, t] * 1e3).round(1), act[t:t + 100].sum(0), None if c is None else c.round(1))


if __name__ == "__main__":
    main()
