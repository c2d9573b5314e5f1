"""Training the spiking insertion actor by a surrogate-gradient policy search over recorded landing points.

The search after contact is blind until the plug drops in: the force-torque sensor reads the same
push wherever the plug rests on the flat top. What a good search needs is a path from the impact point
that soon passes over where the hole is likely to be. The likely places come from trials: each servo
success of a development-seed records.csv gives the hole's offset from the impact point (target centre
minus first contact). Training rolls the actor out on a kinematic model of the search (the tip target
integrates the actor's xy velocity; while the plug is within `clearance` of the hole centre in both
axes it drops in at rate 1 / `drop_time_s`) and minimises, by back-propagation through time with the
spike surrogate gradient, the probability of not being inserted at the horizon plus `time_weight`
times the mean time to insertion. The z output is fitted to the classical admittance on the push
(`robot.insertion.search_action`), so the actor also holds the plug's press. The physics then scores
it (`neurojax trials --insertion --set insertion.policy="spiking"`). Config: configs/insertion_actor.toml.
"""
from __future__ import annotations

import csv
import dataclasses
import time
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from neurojax.engine import config as nconfig
from neurojax.engine.config import rng
from neurojax.experiments.seeds import is_evaluation
from neurojax.paper import insertion_actor as ia
from robot.insertion import InsertionConfig
from robot.socketboard import SOCKETS


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """The policy search ([train] of configs/insertion_actor.toml)."""
    seed: int = dataclasses.field(default=0, metadata=rng(0, 999_999))
    iterations: int = dataclasses.field(default=0, metadata=rng(0, 1_000_000))
    batch: int = dataclasses.field(default=256, metadata=rng(1, 65536))
    lr: float = dataclasses.field(default=3e-3, metadata=rng(0.0, 1.0))          # imitation: Adam, cosine decay
    lr_final: float = dataclasses.field(default=3e-4, metadata=rng(0.0, 1.0))
    search_lr: float = dataclasses.field(default=3e-4, metadata=rng(0.0, 1.0))   # policy search, from the imitation
    search_lr_final: float = dataclasses.field(default=3e-5, metadata=rng(0.0, 1.0))
    clip: float = dataclasses.field(default=1.0, metadata=rng(0.0, 1e6))          # global gradient norm
    horizon_s: float = dataclasses.field(default=30.0, metadata=rng(0.1, 600.0))  # the paper's 30 s
    dt_s: float = dataclasses.field(default=0.1, metadata=rng(0.001, 1.0))        # model step
    clearance_mm: float = dataclasses.field(default=1.6, metadata=rng(0.0, 50.0))  # capture half-width per axis
    edge_mm: float = dataclasses.field(default=0.3, metadata=rng(0.01, 10.0))     # softness of the capture edge
    drop_time_s: float = dataclasses.field(default=0.1, metadata=rng(0.001, 10.0))
    time_weight: float = dataclasses.field(default=0.3, metadata=rng(0.0, 100.0))
    z_weight: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))
    jitter_mm: float = dataclasses.field(default=1.0, metadata=rng(0.0, 50.0))    # gaussian, added to each landing
    warm_iterations: int = dataclasses.field(default=1000, metadata=rng(0, 1_000_000))  # imitation first
    warm_pitch_mm: float = dataclasses.field(default=3.0, metadata=rng(0.1, 50.0))    # of this spiral's field
    warm_speed: float = dataclasses.field(default=5.0, metadata=rng(0.0, 100.0))      # mm/s
    push_low_n: float = dataclasses.field(default=1.0, metadata=rng(0.0, 1000.0))  # push seen during the rollouts
    push_high_n: float = dataclasses.field(default=6.0, metadata=rng(0.0, 1000.0))


@dataclasses.dataclass(frozen=True)
class ESConfig:
    """The fine-tune on insertion episodes in the physics ([es] of configs/insertion_actor.toml; experiments/insertion_es.py)."""
    seed: int = dataclasses.field(default=0, metadata=rng(0, 999_999))
    generations: int = dataclasses.field(default=20, metadata=rng(1, 100_000))
    pairs: int = dataclasses.field(default=16, metadata=rng(1, 4096))          # antithetic pairs per generation
    sigma: float = dataclasses.field(default=0.1, metadata=rng(1e-4, 10.0))     # perturbation std / array RMS
    lr: float = dataclasses.field(default=0.01, metadata=rng(0.0, 1.0))        # Adam
    horizon_s: float = dataclasses.field(default=10.0, metadata=rng(0.1, 600.0))
    time_weight: float = dataclasses.field(default=0.3, metadata=rng(0.0, 100.0))
    force_weight: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))
    arrays: tuple[str, ...] = ("dec_w", "dec_b")   # the params perturbed and stepped (of w1 w2 w3 dec_w dec_b)


@dataclasses.dataclass(frozen=True)
class InsertionActorConfig:
    """configs/insertion_actor.toml."""
    model: ia.ActorConfig = dataclasses.field(default_factory=ia.ActorConfig)
    train: TrainConfig = dataclasses.field(default_factory=TrainConfig)
    es: ESConfig = dataclasses.field(default_factory=ESConfig)


def load_config(path: str | Path | None = None, overrides=()) -> InsertionActorConfig:
    """Load configs/insertion_actor.toml (or `path`) with dotted `key=value` overrides, validated."""
    path = Path(path) if path else nconfig.config_dir() / "insertion_actor.toml"
    cfg = nconfig.load(path, InsertionActorConfig, overrides)
    if len(cfg.model.hidden) != 2 or min(cfg.model.hidden) < 1:
        raise nconfig.ConfigError(f"{path}: model.hidden = {cfg.model.hidden} must be two positive layer sizes")
    bad = sorted(set(cfg.es.arrays) - {*ia.LAYERS, "dec_w", "dec_b"})
    if bad or not cfg.es.arrays:
        raise nconfig.ConfigError(f"{path}: es.arrays = {list(cfg.es.arrays)} must name some of "
                                  f"{[*ia.LAYERS, 'dec_w', 'dec_b']}")
    if cfg.train.push_high_n < cfg.train.push_low_n:
        raise nconfig.ConfigError(f"{path}: train.push_high_n must be >= train.push_low_n")
    return cfg


def landing_offsets(paths, centres_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(target index int[N], hole centre minus first contact f32[N, 2] in mm) of every servo success.

    centres_mm: socket centres f[4, 2] in SOCKETS order (`socketboard.socket_centres` x 1e3). Raises
    ValueError naming the file if a record has an evaluation seed (>= 1,000,000) or no contact point.
    """
    tgt, off = [], []
    need = {"seed", "target", "success", "contact_x_mm", "contact_y_mm"}
    for p in paths:
        with open(p) as f:
            rows = csv.DictReader(f)
            missing = need - set(rows.fieldnames or ())
            if missing:
                raise ValueError(f"{p}: not a records.csv of `neurojax trials`: no column {', '.join(sorted(missing))}")
            for r in rows:
                if is_evaluation(int(r["seed"])):
                    raise ValueError(f"{p}: seed {r['seed']} is an evaluation seed; train on development seeds only")
                if r["success"].lower() != "true":
                    continue
                if not r.get("contact_x_mm"):
                    raise ValueError(f"{p}: a servo success without contact_x_mm / contact_y_mm")
                c = centres_mm[SOCKETS.index(r["target"])]
                tgt.append(SOCKETS.index(r["target"]))
                off.append((c[0] - float(r["contact_x_mm"]), c[1] - float(r["contact_y_mm"])))
    if not tgt:
        raise ValueError(f"{', '.join(map(str, paths))}: no servo success to train on")
    return np.asarray(tgt, np.int32), np.asarray(off, np.float32)


def teacher_vz(ins: InsertionConfig, push):
    """The classical admittance's z velocity (mm/s) on a push (N): -clip(gain (target - push), +-speed_z)."""
    return -jnp.clip(ins.force_gain * (ins.target_force - push), -ins.speed_z, ins.speed_z) * 1e3


def spiral_field(xy, pitch_mm: float, speed: float):
    """Velocity field (mm/s) whose paths from the origin are Archimedean spirals of `pitch_mm` per turn at `speed`.

    At radius r the path turns counter-clockwise and moves out by pitch / (2 pi r) per unit of arc,
    r = pitch / (2 pi) theta; within one pitch of the origin the outward part is what it is at that radius.
    """
    r = jnp.sqrt((xy ** 2).sum(-1, keepdims=True))
    radial = ia.direction(xy)
    tangent = jnp.concatenate([-radial[..., 1:], radial[..., :1]], -1)
    v = tangent + pitch_mm / (2 * jnp.pi * jnp.maximum(r, pitch_mm)) * radial
    return speed * v / jnp.sqrt((v ** 2).sum(-1, keepdims=True))


def rollout(cfg: InsertionActorConfig, params, target, hole, push):
    """Model search of a batch: target int[B], hole mm [B, 2], push N [K, B] -> survival [K + 1, B]."""
    t = cfg.train
    step_act = jax.checkpoint(lambda p, x, f: ia.act(cfg.model, p, x, f, target)[..., :2])

    def body(c, f):
        x, s = c
        v = step_act(params, x, f)
        x = x + v * t.dt_s
        inside = jax.nn.sigmoid((t.clearance_mm - jnp.abs(x - hole)) / t.edge_mm).prod(-1)
        s = s * jnp.exp(-inside * t.dt_s / t.drop_time_s)
        return (x, s), s

    x0 = jnp.zeros(hole.shape, jnp.float32)
    s0 = jnp.ones(hole.shape[:1], jnp.float32)
    return jnp.concatenate([s0[None], jax.lax.scan(body, (x0, s0), push)[1]])


def warm_loss(cfg: InsertionActorConfig, ins: InsertionConfig, params, key, targets):
    """Imitation of `spiral_field` (xy) and the admittance (z) on random observations, relative to the limits."""
    t, m = cfg.train, cfg.model
    k1, k2, k3 = jax.random.split(key, 3)
    xs = jax.random.uniform(k1, (t.batch, 2), minval=-m.offset_range_mm, maxval=m.offset_range_mm)
    fz = jax.random.uniform(k2, (t.batch,), minval=0.0, maxval=m.push_range_n)
    tg = targets[jax.random.randint(k3, (t.batch,), 0, len(targets))]
    v = ia.act(m, params, xs, fz, tg)
    vxy = spiral_field(xs, t.warm_pitch_mm, t.warm_speed)
    xy = jnp.mean(((v[..., :2] - vxy) / m.speed_xy) ** 2)
    z = jnp.mean(((v[..., 2] - teacher_vz(ins, fz)) / m.speed_z) ** 2)
    return xy + t.z_weight * z, dict(miss=jnp.nan, mean_time=jnp.nan, zfit=z, xyfit=xy)


def loss_fn(cfg: InsertionActorConfig, ins: InsertionConfig, params, key, targets, offsets):
    """Coverage loss (not inserted at the horizon + time_weight x mean time / horizon) + z_weight x admittance fit."""
    t, m = cfg.train, cfg.model
    k1, k2, k3, k4, k5 = jax.random.split(key, 5)
    idx = jax.random.randint(k1, (t.batch,), 0, len(targets))
    hole = offsets[idx] + t.jitter_mm * jax.random.normal(k2, (t.batch, 2))
    n = int(round(t.horizon_s / t.dt_s))
    push = jax.random.uniform(k3, (n, t.batch), minval=t.push_low_n, maxval=t.push_high_n)
    surv = rollout(cfg, params, targets[idx], hole, push)
    miss = surv[-1].mean()
    mean_time = surv[:-1].sum(0).mean() * t.dt_s / t.horizon_s
    xs = jax.random.uniform(k4, (t.batch, 2), minval=-m.offset_range_mm, maxval=m.offset_range_mm)
    fz = jax.random.uniform(k5, (t.batch,), minval=0.0, maxval=m.push_range_n)
    vz = ia.act(m, params, xs, fz, targets[idx])[..., 2]
    zfit = jnp.mean(((vz - teacher_vz(ins, fz)) / m.speed_z) ** 2)
    total = miss + t.time_weight * mean_time + t.z_weight * zfit
    return total, dict(miss=miss, mean_time=mean_time * t.horizon_s, zfit=zfit, xyfit=jnp.nan)


def _update_fn(loss, opt):
    """One jitted Adam step on `loss(params, key) -> (value, aux)`."""
    @jax.jit
    def update(params, state, key):
        (value, aux), g = jax.value_and_grad(loss, has_aux=True)(params, key)
        upd, state = opt.update(g, state, params)
        return optax.apply_updates(params, upd), state, value, aux
    return update


def train(cfg: InsertionActorConfig, ins: InsertionConfig, targets: np.ndarray, offsets: np.ndarray,
          log: Callable[[str], None] = print) -> tuple[dict, list[dict]]:
    """`warm_iterations` of imitation (`warm_loss`), then `iterations` of the policy search (`loss_fn`), each with
    Adam and a cosine decay; returns the float params and the per-iteration metrics."""
    t = cfg.train
    params = ia.init_params(cfg.model, jax.random.PRNGKey(t.seed))
    tg, off = jnp.asarray(targets), jnp.asarray(offsets)
    history, t0 = [], time.perf_counter()
    key = jax.random.PRNGKey(t.seed + 1)
    phases = (("imitation", t.warm_iterations, t.lr, t.lr_final, lambda p, k: warm_loss(cfg, ins, p, k, tg)),
              ("policy search", t.iterations, t.search_lr, t.search_lr_final,
               lambda p, k: loss_fn(cfg, ins, p, k, tg, off)))
    for phase, n, lr, lr_final, loss in phases:
        if not n:
            continue
        sched = optax.cosine_decay_schedule(lr, n, alpha=lr_final / lr if lr else 0.0)
        opt = optax.chain(optax.clip_by_global_norm(t.clip), optax.adam(sched))
        state = opt.init(params)

        update = _update_fn(loss, opt)
        for i in range(n):
            key, k = jax.random.split(key)
            params, state, value, aux = update(params, state, k)
            row = {"phase": phase, "iteration": i + 1, "loss": float(value), **{k: float(v) for k, v in aux.items()}}
            history.append(row)
            if i == 0 or (i + 1) % max(1, n // 10) == 0 or i + 1 == n:
                what = (f"not inserted {row['miss']:.3f}, mean time {row['mean_time']:.1f} s" if phase != "imitation"
                        else f"xy fit {row['xyfit']:.4f}")
                log(f"{phase} {i + 1}/{n}: loss {row['loss']:.4f}, {what}, z fit {row['zfit']:.4f} "
                    f"({time.perf_counter() - t0:.0f} s)")
    return params, history
