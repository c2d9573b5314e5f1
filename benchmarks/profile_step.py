"""Where a closed-loop trial-step goes: each part's compile time, run time and roofline limit.

Builds the MJX environment of `neurojax trials` (development seeds), then for each part of one
control step, vmapped over `--batch` trials:
  camera+dvs  the DVS bin of the step's camera poses (render + events + pooling, `camera.kernel`)
  pipeline    one fixed-point pipeline step
  physics     one arm control step (10 MJX substeps)
  step        the whole `env.step`
  rollout     `--segment` steps scanned, the program `neurojax trials` runs (`closed_loop.run_mjx`)
and `reset`, it reports the lowering and compile seconds (AOT, apart from running), the run time per
call (median of `--reps`, device synchronised) and XLA's cost analysis (flops, bytes accessed) with
the time they need at the device's peak rates (`--peak-tflops`, `--peak-tbs`; defaults: H100 SXM
dense fp32 67 TFLOP/s and 3.35 TB/s HBM), the part's roofline limit. Custom calls (the Pallas camera
kernel) are invisible to the cost analysis, so their limit is left out.

    python benchmarks/profile_step.py --batch 1024 --out profile.json    # one GPU
    python benchmarks/profile_step.py --batch 4 --rig cpu --reps 3       # this CPU (small)
    python benchmarks/profile_step.py --batch 2 --rig cpu --kinematics   # the reset's kinematics alone
"""
from __future__ import annotations

import argparse
import json
import time
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.experiments import closed_loop, provenance
from neurojax.experiments import env as E
from neurojax.experiments import trials as cmd
from neurojax.experiments.seeds import check_development_seeds
from robot import arm as rarm

import step_parts as P


def _cost(compiled) -> dict:
    """XLA's flops and bytes accessed of a compiled program (0 where it reports none)."""
    c = compiled.cost_analysis()
    c = c[0] if isinstance(c, (list, tuple)) else (c or {})
    return {"flops": float(c.get("flops", 0.0)), "bytes": float(c.get("bytes accessed", 0.0))}


def _kinematics(env, keys) -> dict:
    """Compile seconds of the reset's tip kinematics (`robot.arm._tip_mjx`) with the arm an argument:
    vmapped over trials, for one trial, and mapped one trial at a time under vmap (as `reset` does),
    and whether the vmapped and the mapped tips are equal bit for bit."""
    site = env.arm.spec.tip_site
    tip = partial(rarm._tip_mjx, site=site)
    q = jax.jit(jax.vmap(lambda k: rarm.reset(env.arm, k).qpos))(keys)
    ways = {"vmapped": (lambda arm, q: jax.vmap(lambda q: tip(arm.mjx_model, q))(q), q),
            "one_trial": (lambda arm, q: tip(arm.mjx_model, q), q[0]),
            "mapped": (lambda arm, q: jax.vmap(lambda q: jax.custom_batching.sequential_vmap(tip)(arm.mjx_model, q))(q), q)}
    out, tips = {}, {}
    for name, (fn, x) in ways.items():
        t = time.perf_counter()
        compiled = jax.jit(fn).lower(env.arm, x).compile()
        out[f"{name}_compile_s"] = round(time.perf_counter() - t, 2)
        tips[name] = np.asarray(compiled(env.arm, x))
        print(name, out[f"{name}_compile_s"], flush=True)
    out["vmapped_equals_mapped"] = bool(np.array_equal(tips["vmapped"], tips["mapped"]))
    return out


def _time(fn, args, reps: int) -> float:
    """Median seconds of `fn(*args)`, each call synchronised."""
    jax.block_until_ready(fn(*args))
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--rig", default="full")
    ap.add_argument("--seed", type=int, default=300000)
    ap.add_argument("--segment", type=int, default=closed_loop.SEGMENT, help="control steps of the rollout part")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--peak-tflops", type=float, default=67.0)
    ap.add_argument("--peak-tbs", type=float, default=3.35)
    ap.add_argument("--kinematics", action="store_true",
                    help="only compile the reset's tip kinematics three ways (vmapped, one trial, mapped as reset does)")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    a = ap.parse_args(argv)
    check_development_seeds(range(a.seed, a.seed + a.batch), "--seed")
    t0 = time.perf_counter()
    env, info = cmd.build_env(cmd.TrialsConfig(backend="mjx", rig=a.rig, time_limit_s=a.segment * 0.02))
    build_s = time.perf_counter() - t0
    items = cmd.make_items(a.batch, "random", a.seed, env.pipe.classes)
    keys = jnp.stack([jax.random.PRNGKey(it["seed"]) for it in items])
    user = jnp.asarray(np.stack([env.pipe.user_input(it["target"]) for it in items]))

    res = {"batch": a.batch, "rig": info["rig"], "kernel": env.kernel, "segment": a.segment,
           "device": jax.devices()[0].device_kind, "jax": jax.__version__, "build_s": round(build_s, 2),
           "provenance": provenance.collect({"paper.toml": None, "robot.toml": None, "scene.toml": None}, None, []),
           "parts": {}}

    def measure(name, fn, args, steps=1):
        t = time.perf_counter()
        lowered = jax.jit(fn).lower(*args)
        lower_s = time.perf_counter() - t
        t = time.perf_counter()
        compiled = lowered.compile()
        compile_s = time.perf_counter() - t
        run_s = _time(compiled, args, a.reps)
        cost = _cost(compiled)
        limit_s = max(cost["flops"] / (a.peak_tflops * 1e12), cost["bytes"] / (a.peak_tbs * 1e12))
        row = {"lower_s": round(lower_s, 2), "compile_s": round(compile_s, 2), "run_ms": round(run_s * 1e3, 3),
               "us_per_trial_step": round(run_s / (a.batch * steps) * 1e6, 3),
               "trial_steps_per_s": round(a.batch * steps / run_s, 1), **cost,
               "roofline_ms": round(limit_s * 1e3, 3)}
        res["parts"][name] = row
        print(name, json.dumps(row), flush=True)
        return compiled

    if a.kinematics:
        res["kinematics"] = _kinematics(env, keys)
    else:
        reset = measure("reset", lambda env, k, u: jax.vmap(partial(E.reset, env))(k, u), (env, keys, user))
        state = reset(env, keys, user)
        step = measure("step", lambda env, s: jax.vmap(partial(E.step, env))(s), (env, state))
        state = step(env, state)                                  # one real step, so spikes and poses are live
        sense = measure("camera+dvs", P.sense, (env, state))
        measure("pipeline", P.brain, (env, state, sense(env, state)[2]))
        measure("physics", P.body, (env, state, P.actor_spikes(state.net)))
        measure("rollout", lambda env, s: closed_loop._rollout_trials(env, s, a.segment), (env, state), a.segment)
    print(json.dumps(res, indent=1))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
