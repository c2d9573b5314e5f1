"""The whole arm on the holed board, C MuJoCo against MJX from the same state and the same tip velocities.

The plug comes down natively at 5 mm/s onto the rim beside the Ethernet hole (`insertion.opening = "plug"`,
no vibration), the tip target is set 0.86 mm (3 N at the arm's 3.5 N/mm) below the board's top, and from
that one state both backends run the same open-loop tip velocities for `--steps` control steps: the plug
pushed outwards at 5 mm/s slides off the rim and drops 1 mm onto the top (`slide_off_rim`), or is pushed
across the hole's edge into the hole (`slide_into_hole`). Per backend: the step's largest -z push
(`push_max`), the steps above `--limit`, and the tip's height. The MJX side runs on this CPU (about 2 s a
control step) in float32, or float64 with `--x64`.

    python benchmarks/mjx_arm_probe.py [--steps 100] [--x64] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="control steps (20 ms) after the contact")
    ap.add_argument("--limit", type=float, default=10.0, help="N: the insertion's max_force")
    ap.add_argument("--x64", action="store_true", help="MJX in float64")
    ap.add_argument("--scenarios", nargs="+", default=["slide_off_rim", "slide_into_hole"])
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    import jax
    jax.config.update("jax_enable_x64", a.x64)
    import jax.numpy as jnp

    from robot import arm as rarm
    from robot import insertion_phase
    from robot.socketboard import SOCKETS

    over = ["insertion.enabled=true", 'insertion.opening="plug"']
    native = rarm.make_arm(rarm.load_config(overrides=over))
    mjx_arm = rarm.make_arm(rarm.load_config(overrides=[*over, 'backend="mjx"']))
    s = native.spec
    still = np.zeros((s.n_substeps, 3))
    cx, cy, sx, sy = native.spec.holes[SOCKETS.index("ethernet")]
    rim = sx / 2 + s.rim / 2          # the rim capsule's line beside the hole, in x
    step = jax.jit(lambda st, v, f: rarm.step_mjx_velocity(mjx_arm, st, v, f))
    rows = []
    for name in a.scenarios:
        # slide_off_rim: land on the rim's outer half, push outwards; slide_into_hole: land on its inner half, push in
        out = name == "slide_off_rim"
        x0 = cx - rim - (0.0008 if out else -0.0008)
        state = rarm.reset(native, np.random.default_rng(424242))
        state, obs = insertion_phase.descend_to_contact(native, state, (x0, cy), 0.005, 3000, lambda k: still)
        if not bool(obs.contact):
            raise SystemExit(f"{name}: no contact at x = {x0:.4f} m")
        state = dataclasses.replace(state, x_des=np.array([*state.x_des[:2], -0.00086]))
        v = np.array([-0.005 if out else 0.005, 0.0, 0.0])
        for backend in ("native", "mjx"):
            t0 = time.perf_counter()
            st = state if backend == "native" else jax.tree.map(jnp.asarray, state)
            push, tip_z = [], []
            for _ in range(a.steps):
                if backend == "native":
                    st, o = rarm.step_native_velocity(native, st, v, still)
                else:
                    st, o = step(st, jnp.asarray(v), jnp.asarray(still))
                push.append(float(o.push_max))
                tip_z.append(float(o.tip_pos[2]) * 1e3)
            p = np.array(push)
            row = {"scenario": name, "backend": backend, "x64": a.x64, "max_push_n": round(float(np.nanmax(p)), 2),
                   "steps_above_limit": int((p > a.limit).sum()), "final_push_n": round(float(p[-1]), 2),
                   "tip_z_mm_first_last": [round(tip_z[0], 2), round(tip_z[-1], 2)],
                   "push_n": [round(x, 2) for x in push], "seconds": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "push_n"}), flush=True)
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
