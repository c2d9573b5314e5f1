"""Deployed fixed-point classifier speed: network steps per second (compile time apart).

Usage: .venv/bin/python benchmarks/bench_classifier.py [--batch 1 8 32] [--steps 23] [--repeats 5]
"""
from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.paper.classifier import deploy
from neurojax.engine.network import build, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--steps", type=int, default=16 + deploy.LATENCY)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    net = build(deploy.standalone_spec())
    print(f"classifier network: {sum(p.size for p in net.spec.populations.values())} neurons; "
          f"{jax.devices()[0].platform}")

    def one(params, ev):
        return run(net, params, net.state, {"events": ev})[1]["cls_out.s"]

    for b in args.batch:
        f = jax.jit(jax.vmap(one, in_axes=(None, 0)))
        ev = jnp.asarray(np.random.default_rng(0).uniform(size=(b, args.steps, 1600)) < 0.08)
        t0 = time.perf_counter()
        jax.block_until_ready(f(net.params, ev))
        compile_s = time.perf_counter() - t0
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(f(net.params, ev))
            times.append(time.perf_counter() - t0)
        best = min(times)
        print(f"batch {b:3d}: compile+first {compile_s:6.2f} s; run {best * 1e3:8.1f} ms for {args.steps} steps "
              f"-> {args.steps / best:8.1f} steps/s per trial-batch, {b * args.steps / best:9.1f} trial-steps/s")


if __name__ == "__main__":
    main()
