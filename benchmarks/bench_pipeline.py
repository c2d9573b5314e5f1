"""Whole-pipeline speed: trial-steps/s of the paper's network at batch B (compile apart, synchronised).

Events are a recorded home-pose run (rate-coded DVS frames) tiled over the batch, so every trial
does the real work of a run. `--dump FILE` also writes every population's spikes and the fields' v
of trial 0, to compare one device with another bit for bit (fixed point must be identical).

    python benchmarks/bench_pipeline.py --events ev.npy --batch 1 256 1024 --steps 200
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.network import run
from neurojax.paper import build_pipeline, load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--events", required=True, help=".npy bool[T, 80, 80] (packed with np.packbits if .npz)")
    ap.add_argument("--batch", nargs="+", type=int, default=[1])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--numerics", default="fixed", choices=["fixed", "float"])
    ap.add_argument("--dump", default=None, help="write trial 0's spikes and v here (.npz)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="configs/paper.toml overrides")
    args = ap.parse_args()
    ev = np.load(args.events)
    if isinstance(ev, np.lib.npyio.NpzFile):
        ev = np.unpackbits(ev["packed"], axis=-1)[..., :80].astype(bool)
    ev = jnp.asarray(ev[:args.steps])
    cfg = load_config(overrides=args.set)
    probes = ()
    if args.dump:
        pops = build_pipeline(cfg, args.numerics).net.spec.populations
        probes = tuple(f"{k}.s" for k in pops) + ("selective.v", "memory.v")
    pipe = build_pipeline(cfg, args.numerics, probes=probes)
    net = pipe.net
    T = ev.shape[0]
    user = jnp.broadcast_to(jnp.asarray(pipe.user_input("ethernet")), (T, 4))
    inputs = {"events": ev, "user": user, "contact": jnp.zeros((T, 1), bool)}
    if args.dump:
        _, out = jax.jit(lambda s, x: run(net, net.params, s, x))(net.state, inputs)
        np.savez_compressed(args.dump, **{k: np.asarray(v) for k, v in out.items()})
    for b in args.batch:
        states = jax.tree.map(lambda a: jnp.broadcast_to(a, (b, *a.shape)), net.state)
        go = jax.jit(jax.vmap(lambda s: run(net, net.params, s, inputs)[0]))
        t0 = time.perf_counter()
        compiled = go.lower(states).compile()
        compile_s = time.perf_counter() - t0
        jax.block_until_ready(compiled(states))
        best = float("inf")
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(states))
            best = min(best, time.perf_counter() - t0)
        n = sum(p.size for p in net.spec.populations.values())
        print(json.dumps({"case": "pipeline", "numerics": args.numerics, "batch": b, "steps": T,
                          "device": jax.devices()[0].device_kind, "neurons": n,
                          "compile_s": round(compile_s, 2), "steps_per_s": round(T / best, 1),
                          "trial_steps_per_s": round(b * T / best, 1)}), flush=True)


if __name__ == "__main__":
    main()
