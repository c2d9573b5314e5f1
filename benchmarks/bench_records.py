"""Host-side cost of turning a trial's step log into its record (`neurojax.experiments.closed_loop.record`), per trial.

Usage: python benchmarks/bench_records.py [--trials 16] [--time-limit 30] [--rate 0.01] [--threads 2]
Builds the full-rig env, fills a StepLog with random spikes (every population, `--rate` per
neuron and step) and times `record` serially and in a thread pool (as `neurojax trials` does).
Prints one JSON line.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from neurojax.experiments import trials as cmd  # noqa: E402
from neurojax.experiments import closed_loop as trial  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--rate", type=float, default=0.01)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    env, _ = cmd.build_env(cmd.TrialsConfig(backend="native", rig="full", time_limit_s=a.time_limit))
    B, T = a.trials, env.steps
    rng = np.random.default_rng(0)
    bits = rng.random((B, T, sum(env.sizes))) < a.rate
    log = trial.StepLog(np.packbits(bits, axis=2), rng.normal(size=(B, T, 3)), np.zeros((B, T), bool),
                        np.full((B, T), -1, np.int32), np.zeros((B, T), bool), np.ones((B, T), bool))
    trial.record(env, log, 0, "usb")
    t = time.perf_counter()
    for i in range(B):
        trial.record(env, log, i, "usb")
    serial = time.perf_counter() - t
    with ThreadPoolExecutor(a.threads) as pool:
        t = time.perf_counter()
        list(pool.map(lambda i: trial.record(env, log, i, "usb"), range(B)))
        pooled = time.perf_counter() - t
    print(json.dumps({"bench": "records", "trials": B, "steps": T, "neurons": int(sum(env.sizes)),
                      "ms_per_trial_serial": round(serial / B * 1e3, 1), "threads": a.threads,
                      "ms_per_trial_pooled": round(pooled / B * 1e3, 1)}))


if __name__ == "__main__":
    main()
