"""Closed-loop trial-steps per second (DVS + pipeline + arm, one 20 ms control step = one trial-step).

Usage:
  python benchmarks/bench_trials.py --backend native --batch 8 --steps 100     # this CPU
  python benchmarks/bench_trials.py --backend mjx --batch 256 --steps 200 --rig full   # GPU (lead)
  python benchmarks/bench_trials.py --backend native --batch 8 --sweep 8 --steps 500   # sweep wall time
Prints one JSON line. Compile time is reported apart; every timing ends with the device synchronised
(host numpy results each step or segment). The first run (compile + run) minus the second run of
the same size (other seeds) is the compile time. mjx runs `--segment` steps per device call and
stops when every trial has ended; trial_steps counts the steps executed (segments x length x batch).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from neurojax.experiments import trials as cmd  # noqa: E402
from neurojax.experiments import closed_loop as trial  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--backend", choices=["native", "mjx"], default="native")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--steps", type=int, default=100, help="control steps per trial (time limit)")
    ap.add_argument("--rig", choices=["cpu", "full"], default="cpu")
    ap.add_argument("--sweep", type=int, default=0, metavar="N", help="also time a full N-trial sweep (run_sweep)")
    ap.add_argument("--energy", action="store_true", help="include the per-trial energy estimate in the sweep")
    ap.add_argument("--segment", type=int, default=trial.SEGMENT, help="mjx: control steps per device call")
    ap.add_argument("--set", action="extend", nargs="+", default=[])
    ap.add_argument("--unroll", choices=["on", "off"], default="on",
                    help="DVS sub-sample scan unrolled or rolled (dvs.unroll)")
    a = ap.parse_args()
    a.set = [*a.set, f"dvs.unroll={'true' if a.unroll == 'on' else 'false'}"]
    dt = 0.02
    args = cmd.TrialsConfig(backend=a.backend, rig=a.rig, time_limit_s=a.steps * dt, overrides=cmd.Overrides.route(a.set))
    t = time.perf_counter()
    env, info = cmd.build_env(args)
    build_s = time.perf_counter() - t
    seeds = list(range(a.batch))
    targets = [env.pipe.classes[i % 4] for i in seeds]
    res = {"backend": a.backend, "rig": info["rig"], "batch": a.batch, "steps": env.steps,
           "device": str(jax.devices()[0]), "unroll": a.unroll == "on",
           "cpu_count": os.cpu_count(), "build_s": round(build_s, 2)}
    if a.backend == "native":
        t = time.perf_counter()
        trial.run_native(env, seeds, targets)
        first = time.perf_counter() - t
        t = time.perf_counter()
        log = trial.run_native(env, [s + 1000 for s in seeds], targets)
        run_s = time.perf_counter() - t
        done = int(log.active.sum())
        res.update(compile_s=round(first - run_s, 2), run_s=round(run_s, 3), trial_steps=done,
                   trial_steps_per_s=round(done / run_s, 1), physics_steps_per_s=round(done * 10 / run_s, 1))
    else:
        run = lambda ss: trial.run_mjx(env, ss, targets, segment=a.segment)  # noqa: E731
        t = time.perf_counter()
        run(seeds)
        first = time.perf_counter() - t
        t = time.perf_counter()
        log = run([s + 1000 for s in seeds])
        run_s = time.perf_counter() - t
        last = int(np.flatnonzero(log.active.any(0)).max()) + 1
        executed = min(env.steps, -(-last // a.segment) * a.segment)  # segments run x segment length
        n = a.batch * executed
        res.update(compile_s=round(first - run_s, 2), run_s=round(run_s, 3), segment=a.segment,
                   steps_executed=executed, trial_steps=n, active_trial_steps=int(log.active.sum()),
                   trial_steps_per_s=round(n / run_s, 1), physics_steps_per_s=round(n * 10 / run_s, 1))
    if a.sweep:
        from neurojax.sweeps import store as sweep
        energy = trial.make_energy_model(env.pipe.net) if a.energy else None
        items = cmd.make_items(a.sweep, "random", 0, env.pipe.classes)
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            recs = sweep.run_sweep(cmd.chunk_runner(env, energy), items, d, chunk_size=a.batch, resume=False,
                                   key_fields=("trial",), progress=False)
            res.update(sweep_trials=a.sweep, sweep_wall_s=round(time.perf_counter() - t, 2),
                       sweep_trial_steps=int(sum(r["steps"] for r in recs)), sweep_energy=bool(a.energy))
    print(json.dumps(res))


if __name__ == "__main__":
    main()
