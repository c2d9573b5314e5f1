"""The whole arm on the holed board, C MuJoCo against MJX from the same state and the same tip velocities.

The plug comes down natively at the servo's descent speed onto the rim beside the Ethernet hole
(`insertion.opening = "plug"`, no vibration), the tip target is set the admittance's press
(`insertion.target_force` at the arm's measured 3.5 N/mm) below the board's top, and from that one state both
backends run the same open-loop tip velocity, the search's `insertion.speed_xy`, for `--steps` control steps:
outwards, so the plug slides off the rim and drops onto the top (`slide_off_rim`), or inwards, across the
hole's edge into the hole and on against its wall (`slide_into_hole`). Per backend: the step's largest -z push
(`push_max`), the steps above `insertion.max_force`, and the tip's height. MJX runs as one `lax.scan` of its
control step, in float32 (about 40 s for 100 steps with compilation on the project's 2-core CPU).

    python benchmarks/mjx_arm_probe.py [--steps 100] [--scenarios slide_off_rim slide_into_hole] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from robot import arm as rarm
from robot import insertion_phase
from robot.socketboard import SOCKETS

STIFFNESS = 3500.0   # N/m: the arm's measured tip stiffness in z (docs/robot.md, "Search policy")
SCENARIOS = ("slide_off_rim", "slide_into_hole")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="control steps (20 ms) after the contact")
    ap.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    if a.steps < 1:
        ap.error(f"--steps must be >= 1, got {a.steps}")

    over = ["insertion.enabled=true", 'insertion.opening="plug"']
    native = rarm.make_arm(rarm.load_config(overrides=over))
    mjx_arm = rarm.make_arm(rarm.load_config(overrides=[*over, 'backend="mjx"']))
    s, ins = native.spec, native.spec.insertion
    still = np.zeros((s.n_substeps, 3))
    cx, cy, sx, _ = s.holes[SOCKETS.index("ethernet")]
    rim = sx / 2 + s.rim / 2          # the rim capsule's line beside the hole, in x (robot/mjcf.py)

    @jax.jit
    def roll(state, v):
        def body(st, _):
            st, o = rarm.step_mjx_velocity(mjx_arm, st, v, jnp.asarray(still))
            return st, (o.push_max, o.tip_pos[2])
        return jax.lax.scan(body, state, None, length=a.steps)[1]

    rows = []
    for name in a.scenarios:
        out = name == "slide_off_rim"   # land on the rim's outer half and push out, or on its inner half and push in
        x0 = cx - rim - (0.0008 if out else -0.0008)
        state = rarm.reset(native, np.random.default_rng(424242))
        state, obs = insertion_phase.descend_to_contact(native, state, (x0, cy), s.ctrl.speed_z, 3000, lambda k: still)
        if not bool(obs.contact):
            raise SystemExit(f"{name}: no contact at x = {x0:.4f} m")
        state = dataclasses.replace(state, x_des=np.array([*state.x_des[:2], -ins.target_force / STIFFNESS]))
        v = np.array([-ins.speed_xy if out else ins.speed_xy, 0.0, 0.0])
        for backend in ("native", "mjx"):
            t0 = time.perf_counter()
            if backend == "native":
                st, push, tip_z = state, [], []
                for _ in range(a.steps):
                    st, o = rarm.step_native_velocity(native, st, v, still)
                    push.append(float(o.push_max))
                    tip_z.append(float(o.tip_pos[2]))
                push, tip_z = np.array(push), np.array(tip_z)
            else:
                push, tip_z = (np.asarray(x, float) for x in roll(jax.tree.map(jnp.asarray, state), jnp.asarray(v)))
            row = {"scenario": name, "backend": backend, "max_push_n": round(float(np.nanmax(push)), 2),
                   "steps_above_limit": int((push > ins.max_force).sum()), "final_push_n": round(float(push[-1]), 2),
                   "tip_z_mm_first_last": [round(tip_z[0] * 1e3, 2), round(tip_z[-1] * 1e3, 2)],
                   "push_n": [round(float(x), 2) for x in push], "seconds": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "push_n"}), flush=True)
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
