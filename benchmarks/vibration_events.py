"""Input events per step at the start of closed-loop trials (the arm at home, before the actor moves)
and the camera's displacement, for the default vibration (white forces + kinematic tremor) and the
vibrator (forces turning at 100 Hz in the physics, no tremor) at several force amplitudes.
Development seeds; native backend.

    python benchmarks/vibration_events.py --rig cpu --steps 40 --trials 4 --forces 20,40,80
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from neurojax.experiments import closed_loop as trial
from neurojax.experiments import trials as cmd


def measure(rig: str, steps: int, seeds: list[int], sets: list[str]) -> dict:
    cfg = cmd.TrialsConfig(backend="native", rig=rig, time_limit_s=steps * 0.02, overrides=cmd.Overrides.route(sets))
    env = cmd.build_env(cfg)[0]
    log = trial.run_native(env, seeds, ["usb"] * len(seeds))
    n = int(log.active.sum(1).min())
    ev = np.stack([trial.unpack(env, log.packed[i, :n])["input"].sum(axis=(1, 2)) for i in range(len(seeds))])[:, 5:]
    return {"set": sets, "events_per_step": float(ev.mean()), "events_per_step_std_over_trials": float(ev.mean(1).std()),
            "steps": n, "ended_early": int((log.active.sum(1) < env.steps).sum()), "tip_xy_std_mm": float(np.nanstd(log.tip[:, 5:n, :2], axis=1).mean() * 1e3)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rig", default="cpu", choices=("cpu", "full"))
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--seed", type=int, default=500)
    ap.add_argument("--forces", default="20,40,80", help="vibrator force amplitudes (N) to try")
    ap.add_argument("--hz", type=float, default=100.0, help="vibrator frequency")
    a = ap.parse_args()
    seeds = list(range(a.seed, a.seed + a.trials))
    rows = [measure(a.rig, a.steps, seeds, [])]
    for f in (float(x) for x in a.forces.split(",")):
        rows.append(measure(a.rig, a.steps, seeds, ['controller.vibration="vibrator"', f"controller.vibrator_force=[{f}, {f}]", f"controller.vibrator_hz={a.hz}",
                                                    "tremor.amplitude_mm=0"]))
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
