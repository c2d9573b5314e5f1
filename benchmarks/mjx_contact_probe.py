"""The plug's contact with the holed board alone, in C MuJoCo and in MJX, from the same model.

The plug's collision box (robot/mjcf.py: box-box pairs with the holed top) on a light peg, hung from two
compliant hinges 50 mm up (the wrist) on a 2 kg carriage that three slide servos hold at about the arm's
measured 3.5 N/mm at the tip; no gravity; the physics step and solver of configs/robot.toml. The board: two
top boxes around a 15.7 mm hole (the plug + 2 mm a side), its floor 15 mm down, and a rim capsule standing
1 mm proud. Each scenario moves the servos' target as the insertion search does (a drop onto the top, one
straddling the hole's edge, a plug pushed off the rim onto the top, a plug pushed over the hole's edge, into
the hole and against its far wall) and records the force sensor between peg and carriage (the FT sensor's
-z push) at every substep, in both engines. Per scenario: the largest push, the steady push over the last
100 substeps, and the substeps above `--limit`.

    python benchmarks/mjx_contact_probe.py [--out FILE.json]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

PLUG = (0.00585, 0.0069, 0.010)  # half sizes (m): the RJ45 plug of configs/robot.toml
MASS, KP, ZETA = 2.0, 3500.0, 0.7
ROT_K, ROT_D = 50.0, 0.5  # N m / rad, N m s / rad: the wrist's compliance about the peg's top, 50 mm up
DT, SUB = 0.002, 10


def model_xml() -> str:
    """Board: two top boxes with a 15.7 mm hole between x = 0 and 15.7 mm (the plug + 2 mm a side), its floor 15 mm
    down, and a rim capsule at x = -20 mm standing 1 mm proud."""
    kv = 2 * ZETA * np.sqrt(KP * MASS)
    act = "\n".join(f'<position joint="{j}" kp="{KP}" kv="{kv:.6g}"/>' for j in ("sx", "sy", "sz"))
    return f"""<mujoco>
  <option timestep="{DT}" integrator="implicitfast" iterations="4" ls_iterations="8" gravity="0 0 0"/>
  <default><geom friction="0.5 0.005 0.0001" condim="3"/></default>
  <worldbody>
    <geom name="top" type="box" size="0.05 0.05 0.0075" pos="-0.05 0 -0.0075" contype="0" conaffinity="1"/>
    <geom name="top_far" type="box" size="0.05 0.05 0.0075" pos="0.0657 0 -0.0075" contype="0" conaffinity="1"/>
    <geom name="floor" type="plane" size="0.2 0.2 0.01" pos="0 0 -0.015" contype="0" conaffinity="1"/>
    <geom name="rim" type="capsule" size="0.001" fromto="-0.02 -0.03 0 -0.02 0.03 0" contype="0" conaffinity="1"/>
    <body name="carriage" pos="0 0 0">
      <joint name="sx" type="slide" axis="1 0 0"/><joint name="sy" type="slide" axis="0 1 0"/>
      <joint name="sz" type="slide" axis="0 0 1"/>
      <geom type="sphere" size="0.001" mass="{MASS}" contype="0" conaffinity="0"/>
      <body name="peg" pos="0 0 0.05">
        <joint name="rx" type="hinge" axis="1 0 0" stiffness="{ROT_K}" damping="{ROT_D}"/>
        <joint name="ry" type="hinge" axis="0 1 0" stiffness="{ROT_K}" damping="{ROT_D}"/>
        <body name="plug" pos="0 0 -0.05">
        <geom type="sphere" size="0.001" mass="0.06" contype="0" conaffinity="0"/>
        <geom name="plug" type="box" size="{PLUG[0]} {PLUG[1]} {PLUG[2]}" pos="0 0 {PLUG[2]}" mass="0"/>
        <site name="ft"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>{act}</actuator>
  <sensor><force name="ft" site="ft"/></sensor>
</mujoco>"""


def scenarios() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (start position f[3], target per control step f[T, 3]): the motions of the search's spikes."""
    press = -3.0 / KP  # the admittance's 3 N press below the surface it meets
    t = np.arange(300) * DT * SUB
    out = {}
    # a 1 mm drop onto the flat top (a plug that slid off the rim), then the press
    out["drop_flat"] = (np.array([-0.03, 0, 0.001]), np.tile([-0.03, 0, press], (len(t), 1)))
    # the same drop straddling the hole's edge: half the plug over the top box
    out["drop_edge"] = (np.array([0.0, 0, 0.001]), np.tile([0.0, 0, press], (len(t), 1)))
    # pressing on the rim (the target below the top), moving +x at 5 mm/s: the plug slides off and drops 1 mm
    x = -0.02 - PLUG[0] + 0.002 + 0.005 * t
    out["slide_off_rim"] = (np.array([x[0], 0, 0.001]), np.stack([x, 0 * t, press + 0 * t], 1))
    # pressing on the top, moving +x over the hole's edge until the plug drops into the hole and meets its far wall
    x = -0.008 + 0.005 * t
    out["slide_into_hole"] = (np.array([x[0], 0, 0.0]), np.stack([x, 0 * t, press + 0 * t], 1))
    return out


def _push_native(m: mujoco.MjModel, start, targets) -> np.ndarray:
    d = mujoco.MjData(m)
    d.qpos[:3] = start
    d.ctrl[:] = start
    mujoco.mj_forward(m, d)
    base = d.sensordata[2]
    push = []
    for tgt in targets:
        d.ctrl[:] = tgt
        for _ in range(SUB):
            mujoco.mj_step(m, d)
            push.append(-(d.sensordata[2] - base))
    return np.array(push)


def _push_mjx(m: mujoco.MjModel, start, targets) -> np.ndarray:
    mx = mjx.put_model(m)
    d = mjx.make_data(mx)
    d = d.replace(qpos=d.qpos.at[:3].set(jnp.asarray(start)), ctrl=jnp.asarray(start))
    d = mjx.forward(mx, d)
    base = d.sensordata[2]

    def ctl(d, tgt):
        def sub(d, _):
            d = mjx.step(mx, d)
            return d, -(d.sensordata[2] - base)
        return jax.lax.scan(sub, d.replace(ctrl=tgt), None, length=SUB)

    _, push = jax.jit(lambda d, t: jax.lax.scan(ctl, d, t))(d, jnp.asarray(targets))
    return np.asarray(push).reshape(-1)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=float, default=10.0, help="N: the insertion's max_force")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    rows = []
    m = mujoco.MjModel.from_xml_string(model_xml())
    for name, (start, targets) in scenarios().items():
        for engine, fn in (("native", _push_native), ("mjx", _push_mjx)):
            t0 = time.perf_counter()
            p = fn(m, start, targets)
            row = {"scenario": name, "engine": engine, "max_push_n": round(float(p.max()), 2),
                   "steady_push_n": round(float(np.median(p[-100:])), 2),
                   "substeps_above_limit": int((p > a.limit).sum()), "seconds": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
