"""The insertion search on both backends from the same landings: native C MuJoCo against the MJX step.

For each servo success of the given records.csv files (development seeds only), the plug descends
straight onto the board at that trial's first-contact point (native, no vibration); from that landing
the search runs for `--seconds` on the native loop (`insertion_phase.run_insertion`) and, all landings
in vmapped batches (`--batch`), inside the MJX closed-loop step (`env.step` with `Env.search_steps`). Prints
inserted / searched, mean time to insertion and the largest search push per backend, how often the two
agree, the steps above `insertion.max_force` and how many of them come within two steps of one without
contact (the plug re-touching after it fell off a rim), and each backend's wall time (the MJX compile apart); writes the figures as JSON
to `--out`, each search's per-step tip and push to `--traces`. `--mjx-only` runs the MJX side alone.

    python benchmarks/insertion_backends.py docs/results/insertion_dev64/records.csv \
        --set 'insertion.opening="plug"' 'insertion.policy="spiking"' --out /tmp/backends.json
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.experiments import closed_loop as trial
from neurojax.experiments import env as E
from neurojax.experiments import trials as cmd
from neurojax.experiments.insertion_es import landing_cases, landings
from robot import arm as rarm
from robot import insertion as ins
from robot import insertion_phase
from robot.socketboard import SOCKETS


def mjx_states(env, cases, lands):
    """A batch of MJX closed-loop states, each in its search phase from its landing."""
    out = []
    for (target, _, seed), (s, o) in zip(cases, lands):
        st = E.reset(env, jax.random.PRNGKey(seed), jnp.asarray(env.pipe.user_input(target)))
        out.append(E.searching_from(env, st, s, o, jax.random.fold_in(jax.random.PRNGKey(seed), 1)))
    return jax.tree.map(lambda *a: jnp.stack(a), *out)


def rollout(env, state, steps: int):
    """`steps` closed-loop steps of one trial; returns only what the search needs (search flag, tip, push)."""
    def body(s, _):
        s = E.step(env, s)
        return s, (s.out.search, s.out.tip, s.out.push)
    return jax.lax.scan(body, state, None, length=steps)[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="+", type=Path)
    ap.add_argument("--set", nargs="*", default=[], help="robot config overrides, e.g. 'insertion.opening=\"plug\"'")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--batch", type=int, default=8, help="MJX landings per device call (memory)")
    ap.add_argument("--n", type=int, default=None, help="only the first N landings")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--mjx-only", action="store_true", help="skip the native searches (a setting's MJX side alone)")
    ap.add_argument("--traces", type=Path, help="also save each search's tip (m) and push (N) per step, both backends (.npz)")
    a = ap.parse_args(argv)
    cases = landing_cases(a.records)[:a.n]
    build = lambda b: cmd.build_env(cmd.TrialsConfig(backend=b, rig="cpu", time_limit_s=0.1, insertion_s=a.seconds,  # noqa: E731
                                                     overrides=cmd.Overrides.route(list(a.set))))[0]
    env_n, env_m = build("native"), build("mjx")
    lands = landings(env_n.arm, cases)[0]
    still = lambda k: np.zeros((env_n.arm.spec.n_substeps, 3))  # noqa: E731
    actor = trial.spiking_actor(env_n.arm.spec.insertion)
    t0 = time.perf_counter()
    nat = []
    for (tg, _, seed), (s, o) in zip(cases, [] if a.mjx_only else lands):
        nat.append(insertion_phase.run_insertion(env_n.arm, s, o, SOCKETS.index(tg), a.seconds, np.random.default_rng(seed),
                                                 still, actor))
        print(f"native {len(nat)}/{len(cases)} searches, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    t_nat = time.perf_counter() - t0
    roll = jax.jit(jax.vmap(lambda st: rollout(env_m, st, env_m.search_steps + 1)))
    batches = [list(range(k, min(k + a.batch, len(cases)))) for k in range(0, len(cases), a.batch)]
    pad = lambda idx: idx + [idx[-1]] * (a.batch - len(idx))  # noqa: E731  (one program for every batch)
    t0 = time.perf_counter()
    compiled = roll.lower(mjx_states(env_m, [cases[i] for i in pad(batches[0])],
                                     [lands[i] for i in pad(batches[0])])).compile()
    t_compile, t_mjx, parts = time.perf_counter() - t0, 0.0, []
    print(f"mjx compiled in {t_compile:.0f} s", file=sys.stderr, flush=True)
    for idx in batches:
        states = mjx_states(env_m, [cases[i] for i in pad(idx)], [lands[i] for i in pad(idx)])
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(states))
        t_mjx += time.perf_counter() - t0
        parts.append([np.asarray(x)[:len(idx)] for x in out])
        print(f"mjx {idx[-1] + 1}/{len(cases)} searches, {t_mjx:.0f} s", file=sys.stderr, flush=True)
    search, tip, push = (np.concatenate([p[k] for p in parts]) for k in range(3))
    cfg, dt = env_m.arm.spec.insertion, env_m.arm.spec.control_dt
    mj = []
    for i, (tg, _, _) in enumerate(cases):
        n = int(search[i].sum())
        ok = bool(ins.inserted(cfg, np.asarray(env_m.arm.spec.holes[SOCKETS.index(tg)]), tip[i, n - 1])) if n else False
        mj.append((ok, n * dt if ok else float("nan"), float(push[i, 1:n].max()) if n > 1 else 0.0, push[i, :n]))
    free = env_m.arm.spec.ctrl.contact_force

    def summary(rows):
        """Insertions, mean time, largest push; the steps above the limit, and how many of them come within
        two steps of one without contact (a re-contact)."""
        t = [r[1] for r in rows if r[0]]
        over = [np.flatnonzero(r[3][1:] > cfg.max_force) + 1 for r in rows]
        return {"inserted": sum(r[0] for r in rows), "mean_time_s": float(np.mean(t)) if t else None,
                "max_push_n": float(max(r[2] for r in rows)), "above_max_force": sum(r[2] > cfg.max_force for r in rows),
                "steps_above_max_force": int(sum(len(k) for k in over)),
                "of_them_within_2_steps_of_one_without_contact": int(sum(
                    sum((r[3][max(j - 2, 0):j] < free).any() for j in k) for r, k in zip(rows, over)))}
    res = {"records": [str(p) for p in a.records], "set": a.set, "seconds": a.seconds, "landings": len(cases),
           "mjx": {**summary(mj), "wall_s": t_mjx, "compile_s": t_compile, "device": str(jax.devices()[0])}}
    if nat:
        res |= {"native": {**summary([(r.inserted, r.time_s, r.peak_force_n, r.push) for r in nat]), "wall_s": t_nat},
                "both": sum(r.inserted and m[0] for r, m in zip(nat, mj)),
                "native_only": sum(r.inserted and not m[0] for r, m in zip(nat, mj)),
                "mjx_only": sum(m[0] and not r.inserted for r, m in zip(nat, mj))}
    if a.traces:
        steps = search.shape[1]
        pad = lambda x: np.concatenate([x, np.full((steps - len(x), *x.shape[1:]), np.nan)])  # noqa: E731
        n = [len(m[3]) for m in mj]
        native = dict(native_tip=np.stack([pad(r.tip) for r in nat]),
                      native_push=np.stack([pad(r.push) for r in nat])) if nat else {}
        np.savez_compressed(a.traces, target=np.array([c[0] for c in cases]), **native,
                            mjx_tip=np.stack([pad(tip[i, :k]) for i, k in enumerate(n)]),
                            mjx_push=np.stack([pad(m[3]) for m in mj]))
    print(json.dumps(res, indent=1))
    if a.out:
        a.out.write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
