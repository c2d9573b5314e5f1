"""Per-part cost of one pipeline step: each connection and each population's neuron update alone.

Every part runs in its own jitted `lax.scan` over the recorded spikes of a real run (the events of
`--events`), at its real shapes and batch 1. The empty scan's cost is printed once and subtracted.
`--trace` also profiles the whole step with jax.profiler and prints XLA's own per-operation times
(the CPU runtime's thunks: fusions, dots, copies of the loop-carried state), their count per step
and their sum, which shows what the parts alone miss (per-operation overhead, state copies).

    taskset -c 1 python benchmarks/profile_pipeline.py --events ev.npy --steps 200
"""
from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.network import _model, run
from neurojax.paper import build_pipeline, load_config


def _best(f, *args, repeats: int) -> float:
    jax.block_until_ready(f(*args))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def _scan_us(fn, xs, repeats: int) -> float:
    """Microseconds per step of a scan that applies `fn` to each step's slice and keeps a sum."""
    def go(xs):
        def body(c, x):
            return c + fn(x).astype(jnp.float32).sum(), None
        return jax.lax.scan(body, jnp.float32(0), xs)[0]
    n = jax.tree.leaves(xs)[0].shape[0]
    return 1e6 * _best(jax.jit(go), xs, repeats=repeats) / n


def _thunks(f, arg, steps: int, top: int) -> None:
    """Profile one call of `f(arg)` and print XLA's per-operation microseconds per step."""
    jax.block_until_ready(f(arg))
    with tempfile.TemporaryDirectory() as d:
        jax.profiler.start_trace(d)
        jax.block_until_ready(f(arg))
        jax.profiler.stop_trace()
        with gzip.open(sorted(glob.glob(f"{d}/**/*.trace.json.gz", recursive=True))[-1]) as fh:
            events = [e for e in json.load(fh)["traceEvents"] if e.get("ph") == "X"]
    total, count = collections.defaultdict(float), collections.Counter()
    for e in events:
        total[e["name"]] += e["dur"]
        count[e["name"]] += 1
    ops = [k for k in total if count[k] >= steps and not k.startswith(("ThunkExecutor", "$"))]
    copies = [k for k in ops if k.startswith("copy")]
    for k in sorted(ops, key=lambda k: -total[k])[:top]:
        print(json.dumps({"part": "xla op", "name": k, "us_per_step": round(total[k] / steps, 2)}))
    print(json.dumps({"part": "xla ops", "per_step": round(sum(count[k] for k in ops) / steps, 1),
                      "us_per_step": round(sum(total[k] for k in ops) / steps, 1),
                      "copies_per_step": round(sum(count[k] for k in copies) / steps, 1),
                      "copies_us_per_step": round(sum(total[k] for k in copies) / steps, 1)}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--events", required=True, help=".npy bool[T, 80, 80]")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--trace", type=int, default=0, metavar="N", help="also print the N slowest XLA ops")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="configs/paper.toml overrides")
    args = ap.parse_args()
    ev = jnp.asarray(np.load(args.events)[:args.steps])
    T = ev.shape[0]
    cfg = load_config(overrides=args.set)
    pipe = build_pipeline(cfg)
    net, pops = pipe.net, pipe.net.spec.populations
    user = jnp.broadcast_to(jnp.asarray(pipe.user_input("ethernet")), (T, 4))
    inputs = {"events": ev, "user": user, "contact": jnp.zeros((T, 1), bool)}
    step = jax.jit(lambda s, x: run(net, net.params, s, x)[0])
    whole = 1e6 * _best(step, net.state, inputs, repeats=args.repeats) / T
    if args.trace:
        _thunks(lambda s: step(s, inputs), net.state, T, args.trace)
    probed = net.probe(tuple(f"{k}.s" for k in pops))
    _, rec = jax.jit(lambda s, x: run(probed, probed.params, s, x))(net.state, inputs)
    src = {k: rec[f"{k}.s"].reshape(T, -1) for k in pops}
    src.update({k: v.reshape(T, -1).astype(jnp.int32) for k, v in inputs.items()})
    empty = _scan_us(lambda x: x[:1], ev.reshape(T, -1), args.repeats)
    rows = []
    for name, c in net.connections.items():
        table = net.params.connections[name]
        us = _scan_us(lambda x, c=c, table=table: c.conn.apply(table, x), src[c.src], args.repeats)
        rows.append(("connection", name, type(c.conn).__name__, us - empty))
    model = _model(net.spec.numerics)
    key = jax.random.PRNGKey(0)
    for k, p in pops.items():
        a = jax.random.randint(key, (T, p.size), -300, 300, jnp.int32)
        prm, st = net.params.neurons[k], net.state.neurons[k]

        def upd(x, prm=prm, st=st):
            x = x.reshape(st.u.shape)
            return model.step(prm, st._replace(u=st.u + x, v=st.v + x), x, jnp.int32(1))[0]
        rows.append(("population", k, p.model, _scan_us(upd, a, args.repeats) - empty))
    for kind, name, typ, us in sorted(rows, key=lambda r: -r[3]):
        print(json.dumps({"part": kind, "name": name, "type": typ, "us_per_step": round(us, 2)}))
    print(json.dumps({"part": "sum of parts", "us_per_step": round(sum(r[3] for r in rows), 1)}))
    print(json.dumps({"part": "empty scan step", "us_per_step": round(empty, 2)}))
    print(json.dumps({"part": "whole step", "us_per_step": round(whole, 1), "steps_per_s": round(1e6 / whole, 1)}))


if __name__ == "__main__":
    main()
