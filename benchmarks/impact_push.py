"""The push of the contact step when the plug meets the board: straight descents from reset poses
(development seeds) with and without the camera's vibration forces, native backend, holes on.

    python benchmarks/impact_push.py --landings 40 --speed 0.005

Variants: `none` (no vibration), `kept` (`insertion.vibrate = true`: the white forces act through the whole
contact step), `stopped` (the default `insertion.vibrate = false`: they stop at the substep after the first
touch). Each landing starts from `robot.arm.reset` with seed `--seed` + k, 4 mm around the reset tip.
"""
from __future__ import annotations

import argparse

import numpy as np

from neurojax.experiments.seeds import check_development_seeds
from robot import arm as rarm
from robot import controller as ctl
from robot import insertion_phase as ip

VARIANTS = {"none": "false", "kept": "true", "stopped": "false"}


def landings(variant: str, n: int, seed: int, speed: float) -> np.ndarray:
    """The contact step's push (N) of `n` descents under one variant; NaN where no contact came."""
    arm = rarm.make_arm(rarm.load_config(overrides=["insertion.enabled=true", f"insertion.vibrate={VARIANTS[variant]}"]))
    s = arm.spec
    out = []
    for k in range(n):
        rng = np.random.default_rng(seed + k)
        state = rarm.reset(arm, rng)
        xy = np.asarray(state.x_des[:2]) + rng.uniform(-0.004, 0.004, 2)
        if variant == "none":
            forces = lambda t: np.zeros((s.n_substeps, 3))
        else:
            forces = lambda t: ctl.vibration_forces(s.ctrl, rng, t, s.n_substeps, s.timestep)
        _, obs = ip.descend_to_contact(arm, state, xy, speed, 8000, forces)
        out.append(float(obs.push_max) if bool(obs.contact) else np.nan)
    return np.array(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--landings", type=int, default=40)
    p.add_argument("--seed", type=int, default=1000, help="first reset seed (development seeds only)")
    p.add_argument("--speed", type=float, default=0.005, help="descent speed, m/s (the servo's speed_z)")
    p.add_argument("--limit", type=float, default=10.0, help="N, the force limit to count pushes above")
    args = p.parse_args()
    try:
        check_development_seeds(range(args.seed, args.seed + args.landings), "--seed")
    except ValueError as err:
        raise SystemExit(f"benchmarks/impact_push.py {err}") from None
    print(f"{args.landings} landings at {args.speed * 1e3:g} mm/s, reset seeds {args.seed}..{args.seed + args.landings - 1}")
    for v in VARIANTS:
        push = landings(v, args.landings, args.seed, args.speed)
        ok = push[np.isfinite(push)]
        print(f"  {v:8s} contacts {ok.size:3d}  push mean {ok.mean():5.2f} N  max {ok.max():5.2f} N  "
              f"above {args.limit:g} N: {(ok > args.limit).sum()}")


if __name__ == "__main__":
    main()
