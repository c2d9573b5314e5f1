"""Engine speed: (a) an 80x80 selective DNF with a 25x25 kernel, (b) 1000 LIF behind a 1000x1000 Dense.

Prints one JSON line per (case, batch): compile time apart, steps/s and neuron-steps/s measured on
the synchronised device over `--steps` steps per call, best of `--repeats`.

    python benchmarks/bench_engine.py --case dnf dense --batch 1 256
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

import neurojax as nj


def dnf_case(numerics: str):
    k, pad = nj.selective_kernel(6, [12, 12], 0)
    net = nj.build(nj.NetworkSpec(
        {"field": nj.LIF((80, 80), du=809, dv=2047, vth=30)},
        (nj.Connect("x", "field", nj.OneToOne(weight=8)),
         nj.Connect("field", "field", nj.Convolution(kernel=k, padding_value=pad))),
        inputs={"x": (80, 80)}, numerics=numerics))
    return net, (80, 80), 0.05


def dense_case(numerics: str):
    rng = np.random.default_rng(0)
    w = rng.integers(0, 12, (1000, 1000))
    net = nj.build(nj.NetworkSpec(
        {"lif": nj.LIF(1000, du=409, dv=1024, vth=200),
         "src": nj.LIF(1000, du=4095, dv=4095, vth=0)},
        (nj.Connect("x", "src", nj.OneToOne(weight=1)), nj.Connect("src", "lif", nj.Dense(weights=w))),
        inputs={"x": (1000,)}, numerics=numerics))
    return net, (1000,), 0.1


CASES = {"dnf": dnf_case, "dense": dense_case}


def bench(case: str, batch: int, steps: int, repeats: int, numerics: str) -> dict:
    net, shape, rate = CASES[case](numerics)
    x = jax.random.bernoulli(jax.random.PRNGKey(0), rate, (batch, *shape))
    states = jax.tree.map(lambda a: jnp.broadcast_to(a, (batch, *a.shape)), net.state)

    def trial(state, pattern):
        def body(s, _):
            s, _ = net.step(net.params, s, {"x": pattern})
            return s, None
        return jax.lax.scan(body, state, None, length=steps)[0]

    go = jax.jit(jax.vmap(trial))
    t0 = time.perf_counter()
    compiled = go.lower(states, x).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(states, x))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = compiled(states, x)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - t0)
    spikes = int(sum(int(s.sum()) for s in jax.tree.leaves(out.spikes)))
    n = sum(p.size for p in net.spec.populations.values())
    return {"case": case, "numerics": numerics, "batch": batch, "device": jax.devices()[0].device_kind,
            "compile_s": round(compile_s, 2), "steps_per_s": round(steps / best, 1),
            "trial_steps_per_s": round(batch * steps / best, 1),
            "neuron_steps_per_s": round(batch * steps * n / best), "last_step_spikes": spikes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--batch", nargs="+", type=int, default=[1, 256])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--numerics", default="fixed", choices=["fixed", "float"])
    args = ap.parse_args()
    for case in args.case:
        for b in args.batch:
            print(json.dumps(bench(case, b, args.steps, args.repeats, args.numerics)), flush=True)


if __name__ == "__main__":
    main()
