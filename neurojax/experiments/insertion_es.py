"""Fine-tuning the spiking insertion actor by evolution strategies on batched MJX insertion episodes.

The kinematic model of `insertion_training` has no contact in it: a plug caught on a rim, pressed on
the top or thrown onto it from an edge scores there as any other. Here every candidate actor searches in
the physics: MJX insertion episodes from recorded landings (each servo success's first-contact point,
the plug brought down natively as `benchmarks/insertion_search.py` does), every candidate on every
landing in one vmapped program. Antithetic gaussian perturbations of the float params named in
`es.arrays` (the deployed integer network's function, `insertion_actor.act`; each array perturbed
relative to its RMS; by default the decoder alone, 33 numbers, which sets the search's speeds) are scored by the mean episode reward, inserted - time_weight x time / horizon - force_weight x (a push
above `insertion.max_force`), ranks centred, and Adam steps on the estimate (OpenAI-ES). The centre is
scored too; the best centre is kept. Config: [es] of configs/insertion_actor.toml.
"""
from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from neurojax.experiments.insertion_training import ESConfig
from neurojax.experiments.seeds import is_evaluation
from neurojax.paper import insertion_actor as ia
from robot import arm as rarm
from robot import insertion as ins
from robot import insertion_phase
from robot.socketboard import SOCKETS


class Landings(NamedTuple):
    """A batch of search starts (leading axis: landing), MJX dtypes."""
    arm: rarm.ArmState
    tip: jax.Array      # f32[L, 3] tip at the contact step (m)
    push: jax.Array     # f32[L] the contact step's push (N)
    target: jax.Array   # int32[L] socket index (SOCKETS order)
    hole: jax.Array     # f32[L, 4] the target's hole (cx, cy, sx, sy)


class Scores(NamedTuple):
    """Per episode: inserted, time to insertion (s; the horizon if not), largest search push (N), bad physics."""
    inserted: jax.Array
    time_s: jax.Array
    peak_n: jax.Array
    bad: jax.Array


def landing_cases(paths) -> list[tuple[str, np.ndarray, int]]:
    """(target, first-contact point xy f64[2] in m (world), seed) of each servo success of records.csv `paths`.

    Raises ValueError naming the file on an evaluation seed (>= 1,000,000): settings and weights are chosen
    on development seeds only.
    """
    out = []
    for p in paths:
        with open(p) as f:
            for r in csv.DictReader(f):
                if r["success"].lower() != "true":
                    continue
                seed = int(r["seed"])
                if is_evaluation(seed):
                    raise ValueError(f"{p}: seed {seed} is an evaluation seed; choose settings on development seeds only")
                out.append((r["target"], np.array([float(r["contact_x_mm"]), float(r["contact_y_mm"])]) * 1e-3, seed))
    return out


def landings(arm: rarm.Arm, cases) -> tuple[list, Landings]:
    """Native landings of `cases` (target name, contact xy m, seed), as `benchmarks/insertion_search.py` makes
    them (reset from the seed, straight down at 5 mm/s onto the contact point): the native (state, obs) of
    each and the batch of them cast to MJX dtypes."""
    still = lambda k: np.zeros((arm.spec.n_substeps, 3))  # noqa: E731
    native = []
    for _, xy, seed in cases:
        s, o = insertion_phase.descend_to_contact(arm, rarm.reset(arm, np.random.default_rng(seed)), xy, 0.005,
                                                  3000, still)
        if not bool(o.contact):
            raise ValueError(f"landing of seed {seed} at {np.round(np.asarray(xy) * 1e3, 1)} mm made no contact")
        native.append((s, o))
    cast = lambda *a: jnp.asarray(np.stack(a), jnp.float32 if np.asarray(a[0]).dtype.kind == "f" else None)  # noqa: E731
    idx = np.array([SOCKETS.index(c[0]) for c in cases], np.int32)
    return native, Landings(jax.tree.map(cast, *[s for s, _ in native]),
                            jnp.asarray(np.stack([o.tip_pos for _, o in native]), jnp.float32),
                            jnp.asarray([float(o.push_max) for _, o in native], jnp.float32), jnp.asarray(idx),
                            jnp.asarray(np.asarray(arm.spec.holes, np.float32)[idx]))


def episode(arm: rarm.Arm, model: ia.ActorConfig, horizon_s: float, params: dict, land: Landings) -> Scores:
    """One search of the float actor `params` from one landing (unbatched `land`), on the MJX arm `arm`, under
    `insertion.reflexes` as in the closed loop; stops once inserted (checked before each step, as the native
    loop does)."""
    cfg, dt = arm.spec.insertion, arm.spec.control_dt
    still = jnp.zeros((arm.spec.n_substeps, 3), jnp.float32)
    centre = land.tip[:2]

    def body(c, k):
        s, tip, push, done, t_in, peak = c
        now = ins.inserted(cfg, land.hole, tip)
        t_in = jnp.where(now & ~done, k, t_in)
        done = done | now | s.bad
        v = ia.act(model, params, (s.x_des[:2] - centre) * 1e3, push, land.target) * 1e-3
        v = ins.reflexes(cfg, v.astype(tip.dtype), tip, push, s.x_des, dt)
        s2, o = rarm.step_mjx_velocity(arm, s, v, still)
        keep = lambda a, b: jax.tree.map(lambda x, y: jnp.where(done, x, y), a, b)  # noqa: E731
        peak = jnp.where(done | (k == 0), peak, jnp.maximum(peak, jnp.nan_to_num(o.push_max)))
        return (keep(s, s2), keep(tip, o.tip_pos), keep(push, o.push_max), done, t_in, peak), None

    n = int(round(horizon_s / dt))
    c0 = (land.arm, land.tip, land.push, jnp.zeros((), bool), jnp.asarray(n, jnp.int32), jnp.zeros((), jnp.float32))
    s, tip, _, done, t_in, peak = jax.lax.scan(body, c0, jnp.arange(n))[0]
    inserted = ~s.bad & ((t_in < n) | ins.inserted(cfg, land.hole, tip))
    return Scores(inserted, jnp.where(t_in < n, t_in, n).astype(jnp.float32) * dt, peak, s.bad)


def reward(es: ESConfig, max_force: float, sc: Scores):
    """Episode reward: inserted - time_weight x time / horizon - force_weight x (peak above max_force)."""
    return (sc.inserted.astype(jnp.float32) - es.time_weight * sc.time_s / es.horizon_s
            - es.force_weight * (sc.peak_n > max_force).astype(jnp.float32))


def _scales(params: dict) -> dict:
    """Each array's RMS (1 where it is all zero): perturbations and steps are relative to it."""
    rms = {k: jnp.sqrt(jnp.mean(jnp.square(v))) for k, v in params.items()}
    return {k: jnp.where(r > 0, r, 1.0) for k, r in rms.items()}


def members(es: ESConfig, centre: dict, scales: dict, key) -> tuple[dict, dict]:
    """The generation's candidates, params with a leading axis of 1 + 2 pairs (the centre, then + eps and - eps
    of each pair, on the arrays of `es.arrays`), and the perturbations eps {name: [pairs, ...]}."""
    keys = jax.random.split(key, len(es.arrays))
    eps = {k: jax.random.normal(kk, (es.pairs,) + centre[k].shape, centre[k].dtype) for kk, k in zip(keys, es.arrays)}
    pm = {k: jnp.concatenate([jnp.zeros((1,) + e.shape[1:], e.dtype), e, -e]) for k, e in eps.items()}
    n = 1 + 2 * es.pairs
    return {k: centre[k] + es.sigma * scales[k] * pm[k] if k in pm else jnp.broadcast_to(v, (n,) + v.shape)
            for k, v in centre.items()}, eps


def mjx_scores(arm: rarm.Arm, model: ia.ActorConfig, es: ESConfig) -> Callable:
    """(candidates, landings) -> Scores [candidates, L]: every candidate (params with a leading axis, `members`)
    on every landing in one jitted MJX program (`arm`: an MJX arm)."""
    def run(pop, land):
        one = lambda p: jax.vmap(lambda lnd: episode(arm, model, es.horizon_s, p, lnd))(land)  # noqa: E731
        return jax.vmap(one)(pop)
    return jax.jit(run)


def native_scores(arm: rarm.Arm, model: ia.ActorConfig, es: ESConfig, native: list) -> Callable:
    """`mjx_scores` on the native backend (`arm`: a native arm): each candidate's float actor searches from each
    native landing of `native` ((state, obs) pairs) in the host loop, `insertion_phase.run_insertion`."""
    act = jax.jit(lambda p, d, f, t: ia.act(model, p, d, f, t))
    still = lambda k: np.zeros((arm.spec.n_substeps, 3))  # noqa: E731

    def run(pop, land):
        n = len(next(iter(pop.values())))
        rows = []
        for m in range(n):
            p = {k: v[m] for k, v in pop.items()}
            actor = lambda d, f, t: np.asarray(act(p, jnp.asarray(d, jnp.float32), jnp.float32(f), jnp.int32(t)),  # noqa: E731
                                               np.float64) * 1e-3
            for (s, o), tg in zip(native, np.asarray(land.target)):
                r = insertion_phase.run_insertion(arm, s, o, int(tg), es.horizon_s, np.random.default_rng(0), still,
                                                  actor)
                rows.append((r.inserted, r.time_s if r.inserted else es.horizon_s, r.peak_force_n, r.bad))
        a = np.array(rows, np.float64).reshape(n, len(native), 4)
        return Scores(jnp.asarray(a[..., 0] > 0), jnp.asarray(a[..., 1], jnp.float32), jnp.asarray(a[..., 2], jnp.float32),
                      jnp.asarray(a[..., 3] > 0))
    return run


def es_gradient(es: ESConfig, fitness: jax.Array, eps: dict, scales: dict) -> dict:
    """Descent direction on the params from the perturbed members' mean rewards f32[2 pairs] (+ then -):
    centred ranks, antithetic differences, in each array's scaled units."""
    ranks = jnp.argsort(jnp.argsort(fitness)).astype(jnp.float32)
    shaped = ranks / (fitness.shape[0] - 1) - 0.5
    d = shaped[:es.pairs] - shaped[es.pairs:]
    return {k: -jnp.tensordot(d, e, axes=1) / (2 * es.pairs * es.sigma) * scales[k] for k, e in eps.items()}


def initial_state(params: dict, es: ESConfig) -> dict:
    """The state `train` starts from: centre `params`, a fresh Adam state, no generation done."""
    return {"params": params, "opt": optax.adam(es.lr).init(params), "generation": 0, "history": [],
            "best": params, "best_reward": -np.inf}


def train(run: Callable, max_force: float, es: ESConfig, params: dict, land: Landings, state: dict | None = None,
          log: Callable[[str], None] = print, checkpoint: Callable[[dict], None] | None = None) -> dict:
    """`es.generations` of OpenAI-ES from `params` (or from `state`, a checkpoint of this function), candidates
    scored by `run` (`mjx_scores` or `native_scores`). Returns the final state: centre params, Adam state,
    generation, history rows, best centre and its reward."""
    scales = _scales(params)
    opt = optax.adam(es.lr)
    state = state or initial_state(params, es)
    t0 = time.perf_counter()
    while state["generation"] < es.generations:
        g = state["generation"]
        key = jax.random.fold_in(jax.random.PRNGKey(es.seed), g)
        pop, eps = members(es, state["params"], scales, key)
        sc = jax.block_until_ready(run(pop, land))
        r = reward(es, max_force, sc).mean(1)
        grad = {k: jnp.zeros_like(v) for k, v in state["params"].items()} | es_gradient(es, r[1:], eps, scales)
        upd, opt_state = opt.update(grad, state["opt"], state["params"])
        c = jax.tree.map(lambda a: np.asarray(a[0]), sc)
        row = {"generation": g + 1, "centre_reward": float(r[0]), "members_mean_reward": float(r[1:].mean()),
               "members_best_reward": float(r[1:].max()), "inserted": int(c.inserted.sum()), "landings": len(c.inserted),
               "mean_time_s": float(c.time_s[c.inserted].mean()) if c.inserted.any() else None,
               "above_max_force": int((c.peak_n > max_force).sum()), "max_push_n": float(c.peak_n.max()),
               "seconds": time.perf_counter() - t0}
        if r[0] > state["best_reward"]:
            state["best"], state["best_reward"] = state["params"], float(r[0])
        state = {**state, "params": optax.apply_updates(state["params"], upd), "opt": opt_state, "generation": g + 1,
                 "history": [*state["history"], row]}
        log(f"generation {g + 1}/{es.generations}: centre inserted {row['inserted']}/{row['landings']}, "
            f"mean time {float('nan') if row['mean_time_s'] is None else row['mean_time_s']:.1f} s, above {max_force:g} N {row['above_max_force']}, "
            f"reward {row['centre_reward']:.3f} (members {row['members_mean_reward']:.3f}, best "
            f"{row['members_best_reward']:.3f}), {row['seconds']:.0f} s")
        if checkpoint:
            checkpoint(state)
    return state


def save_checkpoint(path: Path, state: dict) -> None:
    """Write a `train` state (flax msgpack), atomically."""
    from flax import serialization
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(serialization.msgpack_serialize(jax.tree.map(np.asarray, serialization.to_state_dict(state))))
    tmp.replace(path)


def load_checkpoint(path: Path, template: dict) -> dict:
    """Read a `train` state written by `save_checkpoint` into the structure of `template`."""
    from flax import serialization
    raw = serialization.msgpack_restore(path.read_bytes())
    out = serialization.from_state_dict({k: v for k, v in template.items() if k != "history"}, {
        k: v for k, v in raw.items() if k != "history"})
    hist = raw.get("history", {})
    rows = [hist[k] for k in sorted(hist, key=int)] if isinstance(hist, dict) else list(hist)
    conv = lambda v: v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v  # noqa: E731
    return {**out, "generation": int(out["generation"]), "best_reward": float(out["best_reward"]),
            "history": [{k: conv(v) for k, v in r.items()} for r in rows]}
