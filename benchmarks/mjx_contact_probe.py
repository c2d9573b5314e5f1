"""The plug's contact with the holed board alone, in C MuJoCo and in MJX, from the same model.

The plug's collision box as robot/mjcf.py places it (13.8 mm along world x, 11.7 along y: box-box pairs with
the holed top) on a light peg, hung from two compliant hinges 50 mm up (the wrist) on a 2 kg carriage that
three slide servos hold at about the arm's measured 3.5 N/mm at the tip; no gravity. From configs/robot.toml
and configs/scene.toml: the physics step, substeps, solver, friction, the holes' clearance and depth, the
rim's height. The board: two top boxes around a hole (the plug + the clearance a side), its floor at the
hole depth, and a rim capsule. Each scenario moves the servos' target as the insertion search does (a drop
onto the top, one straddling the hole's edge, a plug pushed off the rim onto the top, a plug pushed over the
hole's edge, into the hole and against its far wall) and records the force sensor between peg and carriage
(the FT sensor's -z push) at every substep, in both engines. Per scenario: the largest push, the steady push
over the last 100 substeps, and the substeps above the insertion's `max_force`.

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

from robot import arm as rarm
from robot import camera, mjcf

MASS, KP, ZETA = 2.0, 3500.0, 0.7  # carriage kg, N/m (the arm's measured tip stiffness, docs/robot.md), damping ratio
ROT_K, ROT_D = 50.0, 0.5  # N m / rad, N m s / rad: the wrist's compliance about the peg's top, 50 mm up


def model_xml(cfg: rarm.RobotConfig, rim_h: float) -> str:
    """Top boxes left of x = 0 and right of the hole's width, the floor at the hole depth, a rim at x = -20 mm."""
    ph, ins = cfg.physics, cfg.insertion
    hx, hy, hz = cfg.tool.plug_size[1] / 2, cfg.tool.plug_size[0] / 2, cfg.tool.plug_size[2] / 2
    hole = 2 * hx + 2 * ins.clearance
    kv = 2 * ZETA * np.sqrt(KP * MASS)
    act = "\n".join(f'<position joint="{j}" kp="{KP}" kv="{kv:.6g}"/>' for j in ("sx", "sy", "sz"))
    return f"""<mujoco>
  <option timestep="{ph.timestep}" integrator="{ph.integrator}" iterations="{ph.iterations}"
          ls_iterations="{ph.ls_iterations}" gravity="0 0 0"/>
  <default><geom friction="{ins.friction} 0.005 0.0001" condim="3"/></default>
  <worldbody>
    <geom name="top" type="box" size="0.05 0.05 {ins.depth / 2}" pos="-0.05 0 {-ins.depth / 2}"
          contype="0" conaffinity="1"/>
    <geom name="top_far" type="box" size="0.05 0.05 {ins.depth / 2}" pos="{hole + 0.05} 0 {-ins.depth / 2}"
          contype="0" conaffinity="1"/>
    <geom name="floor" type="plane" size="0.2 0.2 0.01" pos="0 0 {-ins.depth}" contype="0" conaffinity="1"/>
    <geom name="rim" type="capsule" size="{rim_h}" fromto="-0.02 -0.03 0 -0.02 0.03 0" contype="0" conaffinity="1"/>
    <body name="carriage" pos="0 0 0">
      <joint name="sx" type="slide" axis="1 0 0"/><joint name="sy" type="slide" axis="0 1 0"/>
      <joint name="sz" type="slide" axis="0 0 1"/>
      <geom type="sphere" size="0.001" mass="{MASS}" contype="0" conaffinity="0"/>
      <body name="peg" pos="0 0 0.05">
        <joint name="rx" type="hinge" axis="1 0 0" stiffness="{ROT_K}" damping="{ROT_D}"/>
        <joint name="ry" type="hinge" axis="0 1 0" stiffness="{ROT_K}" damping="{ROT_D}"/>
        <body name="plug" pos="0 0 -0.05">
          <geom type="sphere" size="0.001" mass="0.06" contype="0" conaffinity="0"/>
          <geom name="plug" type="box" size="{hx} {hy} {hz}" pos="0 0 {hz}" mass="0"/>
          <site name="ft"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>{act}</actuator>
  <sensor><force name="ft" site="ft"/></sensor>
</mujoco>"""


def scenarios(cfg: rarm.RobotConfig, rim_h: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (start position f[3], target per control step f[T, 3]): the motions of the search's spikes."""
    ins = cfg.insertion
    hx = cfg.tool.plug_size[1] / 2
    press = -ins.target_force / KP  # the admittance's press below the surface it meets
    t = np.arange(300) * cfg.physics.timestep * cfg.physics.n_substeps
    x = lambda x0: x0 + ins.speed_xy * t  # noqa: E731  the search's xy speed
    line = lambda xs: np.stack([xs, 0 * t, press + 0 * t], 1)  # noqa: E731
    return {
        # a drop of the rim's height onto the flat top (a plug that slid off the rim), then the press
        "drop_flat": (np.array([-0.03, 0, rim_h]), np.tile([-0.03, 0, press], (len(t), 1))),
        # the same drop straddling the hole's edge: half the plug over the top box
        "drop_edge": (np.array([0.0, 0, rim_h]), np.tile([0.0, 0, press], (len(t), 1))),
        # pressing on the rim (the target below the top), moving +x: the plug slides off and drops onto the top
        "slide_off_rim": (np.array([-0.02 - hx + 0.002, 0, rim_h]), line(x(-0.02 - hx + 0.002))),
        # pressing on the top, moving +x over the hole's edge until the plug drops into the hole and meets its far wall
        "slide_into_hole": (np.array([-0.008, 0, 0.0]), line(x(-0.008))),
    }


def _push_native(m: mujoco.MjModel, sub: int, start, targets) -> np.ndarray:
    d = mujoco.MjData(m)
    d.qpos[:3] = start
    d.ctrl[:] = start
    mujoco.mj_forward(m, d)
    base = d.sensordata[2]
    push = []
    for tgt in targets:
        d.ctrl[:] = tgt
        for _ in range(sub):
            mujoco.mj_step(m, d)
            push.append(-(d.sensordata[2] - base))
    return np.array(push)


def mjx_pusher(m: mujoco.MjModel, sub: int):
    """(start, targets) -> pushes per substep on MJX: one jitted program for every scenario of the same length."""
    mx = mjx.put_model(m)

    def run(start, targets):
        d = mjx.make_data(mx)
        d = mjx.forward(mx, d.replace(qpos=d.qpos.at[:3].set(start), ctrl=start))
        base = d.sensordata[2]

        def ctl(d, tgt):
            def one(d, _):
                d = mjx.step(mx, d)
                return d, -(d.sensordata[2] - base)
            return jax.lax.scan(one, d.replace(ctrl=tgt), None, length=sub)

        return jax.lax.scan(ctl, d, targets)[1].reshape(-1)

    run = jax.jit(run)
    return lambda start, targets: np.asarray(run(jnp.asarray(start, jnp.float32), jnp.asarray(targets, jnp.float32)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    cfg = rarm.load_config()
    rim_h = mjcf.arm_board(camera.load_rig().scene).rim_height
    sub, limit = cfg.physics.n_substeps, cfg.insertion.max_force
    m = mujoco.MjModel.from_xml_string(model_xml(cfg, rim_h))
    engines = (("native", lambda st, tg: _push_native(m, sub, st, tg)), ("mjx", mjx_pusher(m, sub)))
    rows = []
    for name, (start, targets) in scenarios(cfg, rim_h).items():
        for engine, fn in engines:
            t0 = time.perf_counter()
            p = fn(start, targets)
            row = {"scenario": name, "engine": engine, "max_push_n": round(float(p.max()), 2),
                   "steady_push_n": round(float(np.median(p[-100:])), 2),
                   "substeps_above_limit": int((p > limit).sum()), "seconds": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
