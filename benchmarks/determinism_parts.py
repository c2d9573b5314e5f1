"""Which part of the closed-loop step gives different results from the same inputs on this device.

Runs `--n` closed-loop trials (MJX physics, development seeds) for `--steps` control steps. At each
step every part (camera + DVS bin, pipeline step, arm control step) is evaluated twice from the same
inputs, and the two outputs compared leaf by leaf; a second rollout of the whole loop is compared
with the first at the end. Prints, per part, the steps at which the two evaluations differed and the
largest difference. Run it again under XLA_FLAGS=--xla_gpu_deterministic_ops=true to see what the
flag fixes.

    python benchmarks/determinism_parts.py --n 64 --steps 150

Differences are reduced on the device (a scalar per comparison comes back). Each mode compiles the
four programs anew (the flag changes the persistent cache's key).
"""
from __future__ import annotations

import argparse
import json
import os
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.experiments import env as E
from neurojax.experiments import trials as cmd
from neurojax.experiments.seeds import check_development_seeds

import step_parts as P


@jax.jit
def _diff(a, b) -> jax.Array:
    """Largest absolute difference between two pytrees, on the device (0 when equal; inf on a NaN
    mismatch): only a scalar comes back to the host, not the states."""
    def leaf(x, y):
        if jnp.issubdtype(x.dtype, jnp.inexact):
            nan = jnp.any(jnp.isnan(x) != jnp.isnan(y))
            d = jnp.max(jnp.nan_to_num(jnp.abs(x.astype(jnp.float32) - y.astype(jnp.float32))), initial=0.0)
            return jnp.where(nan, jnp.inf, d)
        return jnp.any(x != y).astype(jnp.float32)
    return jnp.max(jnp.stack([leaf(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))] + [jnp.float32(0)]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--seed", type=int, default=300000)
    ap.add_argument("--rig", default="full")
    ap.add_argument("--out", default=None, help="write the counts here as JSON")
    a = ap.parse_args(argv)
    check_development_seeds(range(a.seed, a.seed + a.n), "--seed")
    env, _ = cmd.build_env(cmd.TrialsConfig(backend="mjx", rig=a.rig, time_limit_s=a.steps * 0.02))
    items = cmd.make_items(a.n, "random", a.seed, env.pipe.classes)
    keys = jnp.stack([jax.random.PRNGKey(it["seed"]) for it in items])
    user = jnp.asarray(np.stack([env.pipe.user_input(it["target"]) for it in items]))

    sense, brain, body = (jax.jit(f) for f in (P.sense, P.brain, P.body))
    step = jax.jit(jax.vmap(partial(E.step, env)))
    parts = {"camera+dvs": [], "pipeline": [], "physics": []}
    worst = dict.fromkeys(parts, 0.0)
    state = jax.jit(jax.vmap(partial(E.reset, env)))(keys, user)
    start = state
    for t in range(a.steps):
        ev = [sense(env, state) for _ in range(2)]
        net = [brain(env, state, ev[0][2]) for _ in range(2)]
        actor = P.actor_spikes(net[0])
        arm = [body(env, state, actor) for _ in range(2)]
        for name, (x, y) in (("camera+dvs", ev), ("pipeline", net), ("physics", arm)):
            d = float(_diff(x, y))
            if d:
                parts[name].append(t)
                worst[name] = max(worst[name], d)
        state = step(state)
    again = start
    for _ in range(a.steps):
        again = step(again)
    whole = {"state": float(_diff(state, again)), "records_fields": float(_diff(state.out, again.out))}
    res = {"n": a.n, "steps": a.steps, "device": str(jax.devices()[0].device_kind),
           "xla_deterministic_ops": "--xla_gpu_deterministic_ops=true" in os.environ.get("XLA_FLAGS", ""),
           "parts": {k: {"steps_differing": len(v), "first": v[0] if v else None, "max_abs_diff": worst[k]}
                     for k, v in parts.items()},
           "rollout_twice_max_abs_diff": whole}
    print(json.dumps(res, indent=1))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
