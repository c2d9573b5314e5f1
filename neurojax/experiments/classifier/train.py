"""SLAYER-style training of the spiking CNN on generated gated socket sequences (flax + optax).

Loss: SLAYER's spike-rate loss, the mean squared error between each output neuron's spike rate
over the T bins and its target (true class `true_rate`, others `false_rate`). Gradients flow
through time (BPTT of the LIF scans) with the surrogate spike derivative of scnn.spike.
Optimiser: Adam, lr 1e-3, batch 16 (paper, Classification), cosine-decayed to `lr_final` (1e-3 = constant). Deterministic from `train.seed`:
parameter init PRNGKey(seed), batch order and on-the-fly augmentation (shift up to +-shift_px,
event dropout) default_rng(seed), scenes data.train_seeds(seed, n).
"""
from __future__ import annotations

import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from neurojax.experiments.classifier import data as cdata
from neurojax.experiments.classifier.config import ClassifierConfig
from neurojax.paper.classifier.scnn import SCNN


def rate_loss(out: jax.Array, y: jax.Array, true_rate: float, false_rate: float) -> jax.Array:
    """SLAYER spike-rate loss of output spikes out [B, T, K] against labels y int[B]."""
    rate = out.mean(axis=1)
    target = jnp.where(jax.nn.one_hot(y, out.shape[-1]) > 0, true_rate, false_rate)
    return jnp.mean((rate - target) ** 2)


def jitter_batch(g: np.random.Generator, x: np.ndarray, shift_px: int, dropout: float) -> np.ndarray:
    """On-the-fly augmentation: shift each sample by up to +-shift_px (zero fill), drop events."""
    out = np.zeros_like(x)
    H, W = x.shape[-2:]
    for i in range(len(x)):
        dy, dx = g.integers(-shift_px, shift_px + 1, 2)
        ys, yd = slice(max(-dy, 0), H - max(dy, 0)), slice(max(dy, 0), H - max(-dy, 0))
        xs, xd = slice(max(-dx, 0), W - max(dx, 0)), slice(max(dx, 0), W - max(-dx, 0))
        out[i, :, yd, xd] = x[i, :, ys, xs]
    if dropout > 0:
        out &= g.uniform(size=out.shape) >= g.uniform(0, dropout, (len(x),) + (1,) * (x.ndim - 1))
    return out


def make_train_data(cfg: ClassifierConfig, on_chunk=None) -> tuple[np.ndarray, np.ndarray]:
    """The training samples of `cfg`: bool[n_train, T, 40, 40] and int32[n_train] (4 per scene).

    `on_chunk(k)` is called with the k scenes sensed by each chunk (a progress line)."""
    n_scenes = -(-cfg.train.n_train // 4)
    x, y = cdata.cached_dataset(cfg.data, cdata.train_seeds(cfg.train.seed, n_scenes), cfg.train.cache_dir or None,
                                on_chunk=on_chunk)
    return x[:cfg.train.n_train], y[:cfg.train.n_train]


def eval_seeds(cfg: ClassifierConfig) -> np.ndarray:
    """Scene seeds of the held-out set of `cfg` (4 samples per scene, from data.HELD_OUT_BASE)."""
    return cdata.held_out_seeds(cfg.eval.seed, -(-cfg.eval.n_test // 4))


def make_test_data(cfg: ClassifierConfig, on_chunk=None) -> tuple[np.ndarray, np.ndarray]:
    """The held-out samples of `cfg`: sample 4i + k is quadrant k of scene eval_seeds(cfg)[i].

    `on_chunk(k)` is called with the k scenes sensed by each chunk (a progress line)."""
    x, y = cdata.cached_dataset(cfg.data, eval_seeds(cfg), cfg.train.cache_dir or None, on_chunk=on_chunk)
    return x[:cfg.eval.n_test], y[:cfg.eval.n_test]


def predict_float(cfg: ClassifierConfig, params, x: np.ndarray, batch: int = 64) -> np.ndarray:
    """Output spike counts int[n, K] of the float model on samples x bool[n, T, 40, 40]."""
    model = SCNN(cfg.model)
    f = jax.jit(lambda p, xb: model.apply(p, xb).sum(axis=1))
    out = []
    for i in range(0, len(x), batch):
        xb = x[i:i + batch]
        pad = batch - len(xb)
        xb = np.concatenate([xb, np.zeros((pad,) + xb.shape[1:], xb.dtype)]) if pad else xb
        out.append(np.asarray(f(params, jnp.asarray(xb, jnp.float32)))[:batch - pad])
    return np.concatenate(out).astype(np.int64) if out else np.zeros((0, cfg.model.n_classes), np.int64)


def train(cfg: ClassifierConfig, x: np.ndarray, y: np.ndarray, log: Callable[[str], None] = print,
          on_epoch: Callable[[object, list], None] | None = None):
    """Train the SCNN on x bool[n, T, 40, 40], y int[n]; returns (flax params, history list of dicts).

    `on_epoch(params, history)` runs after every epoch (the command saves a checkpoint there, so an
    interrupted run keeps its last finished epoch).
    """
    tc = cfg.train
    model = SCNN(cfg.model)
    params = model.init(jax.random.PRNGKey(tc.seed), jnp.zeros((1,) + x.shape[1:], jnp.float32))
    if tc.init_weights:
        from neurojax.paper.classifier import deploy
        init = deploy.load_weights(tc.init_weights)
        if init.model.du != cfg.model.du:  # weights trained with another current decay: same rates
            init = deploy.retime(init, cfg.model.du)
        params = deploy.float_params(init)
    order_rng = np.random.default_rng(tc.seed)
    n = len(x)
    nb = max(n // tc.batch, 1)
    lr = optax.cosine_decay_schedule(tc.lr, tc.epochs * nb, tc.lr_final / tc.lr) if tc.lr > 0 else tc.lr
    opt = optax.adam(lr)
    opt_state = opt.init(params)

    def loss_fn(p, xb, yb):
        out = model.apply(p, xb)
        return rate_loss(out, yb, tc.true_rate, tc.false_rate), out

    @jax.jit
    def step(p, o, xb, yb):
        (loss, out), g = jax.value_and_grad(loss_fn, has_aux=True)(p, xb, yb)
        upd, o = opt.update(g, o, p)
        correct = jnp.sum(jnp.argmax(out.sum(axis=1), -1) == yb)
        return optax.apply_updates(p, upd), o, loss, correct

    history = []
    for epoch in range(tc.epochs):
        t0 = time.time()
        perm = order_rng.permutation(n)
        losses, correct = [], 0
        for b in range(nb):
            idx = perm[b * tc.batch:(b + 1) * tc.batch]
            xb = jitter_batch(order_rng, x[idx], tc.shift_px, tc.dropout)
            params, opt_state, loss, c = step(params, opt_state, jnp.asarray(xb, jnp.float32),
                                              jnp.asarray(y[idx]))
            losses.append(float(loss))
            correct += int(c)
        rec = {"epoch": epoch + 1, "loss": float(np.mean(losses)), "train_acc": correct / (nb * min(tc.batch, n)),
               "seconds": time.time() - t0}
        history.append(rec)
        log(f"epoch {rec['epoch']:3d}  loss {rec['loss']:.4f}  train acc {rec['train_acc']:.3f}  "
            f"({rec['seconds']:.1f} s)")
        if on_epoch is not None:
            on_epoch(params, history)
    return params, history
