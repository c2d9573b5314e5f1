"""Dynamic vision sensor: log-intensity frames -> events per 20 ms bin -> 80x80 binary input spikes.

Per pixel a reference log intensity is kept; whenever the current log intensity departs from it by
the pixel's ON (or OFF) contrast threshold, events are emitted and the reference moves by one
threshold per event (up to the refractory limit per sub-sample). Thresholds carry fixed per-pixel
mismatch; the reference leaks down slowly (leak ON events); shot noise adds random events. Several
camera sub-samples per bin stand in for continuous time. Polarity is dropped and events are binned
per 20 ms (paper, Data Capture), then average-pooled to 80x80 and rate-coded into binary spikes (probability pooled / spike_saturation), so denser sockets drive the fields harder.
Pooling is a pair of matrices (rows, cols), so the pooling choice is data, not a retrace.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.config import choices, rng


ROWS = 8  # image rows per block of `sense_blocks`: under vmap a block is batch x 8 rows, kept in a core's L2 cache


@dataclasses.dataclass(frozen=True)
class DVSConfig:
    """DVS sensor and downsampling settings ([dvs] in configs/scene.toml)."""
    c_on: float = dataclasses.field(default=0.2, metadata=rng(0.01, 5.0))
    c_off: float = dataclasses.field(default=0.2, metadata=rng(0.01, 5.0))
    mismatch_sigma: float = dataclasses.field(default=0.03, metadata=rng(0.0, 1.0))
    refractory_ms: float = dataclasses.field(default=0.1, metadata=rng(0.0, 1000.0))
    shot_rate_hz: float = dataclasses.field(default=0.1, metadata=rng(0.0, 1e4))
    leak_rate_hz: float = dataclasses.field(default=0.1, metadata=rng(0.0, 1e4))
    bin_ms: float = dataclasses.field(default=20.0, metadata=rng(0.1, 1e4))
    n_sub: int = dataclasses.field(default=10, metadata=rng(1, 1000))
    pool: str = dataclasses.field(default="blocks", metadata=choices("blocks", "crop"))
    out_size: int = dataclasses.field(default=80, metadata=rng(1, 4096))
    spike_saturation: float = dataclasses.field(default=60.0, metadata=rng(0.0, 1e4))
    unroll: bool = True   # unroll the sub-sample scan (faster on XLA:CPU; rolled compiles faster)


class DVSParams(NamedTuple):
    """Sensor parameters as arrays (sweepable, vmappable)."""
    c_on: jax.Array            # f32[] mean ON contrast threshold, log units
    c_off: jax.Array           # f32[] mean OFF contrast threshold, log units
    mismatch_sigma: jax.Array  # f32[] relative per-pixel threshold spread (used by init)
    refractory_s: jax.Array    # f32[] refractory period, seconds
    shot_rate_hz: jax.Array    # f32[] shot-noise events per pixel per second
    leak_rate_hz: jax.Array    # f32[] leak ON events per pixel per second
    bin_s: jax.Array           # f32[] bin length, seconds (paper: 20 ms)
    pool_rows: jax.Array       # f32[out, H] average-pooling weights over image rows
    pool_cols: jax.Array       # f32[out, W] average-pooling weights over image columns
    spike_saturation: jax.Array  # f32[] pooled mean events per pixel at which an input pixel always spikes


class DVSState(NamedTuple):
    """Per-pixel sensor state."""
    ref: jax.Array      # f32[H, W] reference log intensity
    t_since: jax.Array  # f32[H, W] seconds since the pixel's last event
    c_on: jax.Array     # f32[H, W] this pixel's ON threshold (fixed mismatch)
    c_off: jax.Array    # f32[H, W] this pixel's OFF threshold


def pool_matrix(n_in: int, n_out: int, start: float, length: float) -> np.ndarray:
    """Area-weighted average pooling f64[n_out, n_in] of the span [start, start+length) into n_out cells."""
    s = length / n_out
    lo = start + s * np.arange(n_out)[:, None]
    j = np.arange(n_in)[None, :]
    overlap = np.clip(np.minimum(lo + s, j + 1) - np.maximum(lo, j), 0.0, None)
    return overlap / s


def make_params(cfg: DVSConfig, height: int, width: int) -> DVSParams:
    """Build `DVSParams` for a height x width sensor.

    pool="blocks": the whole frame, 640x480 -> 80x80 with 8x6-pixel blocks (one average pooling
    layer, as in the paper; the 80x80 field is squeezed 4:3 horizontally but keeps the full view
    the board was framed for). pool="crop": the centre height x height square, 6x6 blocks (square
    pixels, but a quarter of the view, the outer parts of the side sockets, is lost).
    """
    n = cfg.out_size
    if cfg.pool == "blocks":
        rows, cols = pool_matrix(height, n, 0, height), pool_matrix(width, n, 0, width)
    else:
        side = min(height, width)
        rows = pool_matrix(height, n, (height - side) / 2, side)
        cols = pool_matrix(width, n, (width - side) / 2, side)
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    return DVSParams(
        c_on=f32(cfg.c_on), c_off=f32(cfg.c_off), mismatch_sigma=f32(cfg.mismatch_sigma),
        refractory_s=f32(cfg.refractory_ms * 1e-3), shot_rate_hz=f32(cfg.shot_rate_hz),
        leak_rate_hz=f32(cfg.leak_rate_hz), bin_s=f32(cfg.bin_ms * 1e-3), pool_rows=f32(rows),
        pool_cols=f32(cols), spike_saturation=f32(cfg.spike_saturation))


def init(key: jax.Array, params: DVSParams, log_i0: jax.Array) -> DVSState:
    """Sensor state looking at `log_i0` (f32[H, W]): mismatched thresholds, random reference phase."""
    k_on, k_off, k_ref = jax.random.split(key, 3)
    shape = log_i0.shape
    spread = lambda k, c: c * jnp.maximum(1 + params.mismatch_sigma * jax.random.normal(k, shape), 0.25)  # noqa: E731
    c_on, c_off = spread(k_on, params.c_on), spread(k_off, params.c_off)
    phase = jax.random.uniform(k_ref, shape, jnp.float32, -0.5, 0.5) * jnp.minimum(c_on, c_off)
    return DVSState(ref=log_i0 + phase, t_since=jnp.full(shape, 1.0, jnp.float32), c_on=c_on, c_off=c_off)


def _substep(refractory_s: jax.Array, leak_rate_hz: jax.Array, s: DVSState, log_i: jax.Array,
             dt: jax.Array) -> tuple[DVSState, jax.Array]:
    """Advance every pixel by dt seconds to `log_i`; returns new state and int32[H, W] event counts.

    Select constants are strongly typed f32, so the same code lowers inside the Pallas kernel.
    """
    return _events(refractory_s, s, leak_rate_hz * dt * s.c_on, log_i, dt)


def _events(refractory_s: jax.Array, s: DVSState, leak: jax.Array, log_i: jax.Array,
            dt: jax.Array) -> tuple[DVSState, jax.Array]:
    """`_substep` given the reference's leak over dt, `leak` = leak_rate_hz * dt * c_on (f32[H, W])."""
    zero = np.float32(0)
    t = s.t_since + dt
    cap = jnp.maximum(1.0, jnp.floor(dt / jnp.maximum(refractory_s, 1e-9) * (1 + 1e-5)))
    ready = t >= refractory_s
    ref = s.ref - leak
    diff = log_i - ref
    n_on = jnp.clip(jnp.floor(diff / s.c_on), 0.0, cap)
    n_off = jnp.clip(jnp.floor(-diff / s.c_off), 0.0, cap)
    n_on, n_off = jnp.where(ready, n_on, zero), jnp.where(ready, n_off, zero)
    n = n_on + n_off
    ref = ref + n_on * s.c_on - n_off * s.c_off
    return s._replace(ref=ref, t_since=jnp.where(n > 0, zero, t)), n.astype(jnp.int32)


def row_block(height: int, rows: int = ROWS) -> int:
    """Largest divisor of `height` not above `rows`: the image rows per block of `sense_blocks`."""
    return max(d for d in range(1, min(rows, height) + 1) if height % d == 0)


def sense_blocks(params: DVSParams, state: DVSState, log_frames: jax.Array,
                 rows: int = ROWS) -> tuple[DVSState, jax.Array]:
    """All sub-steps of one bin on frames f32[n_sub, H, W], a block of `row_block(H, rows)` rows at a time.

    Returns the new state and int32[H, W] events per pixel (before shot noise). Pixels are
    independent, so each block runs the whole bin while its arrays stay in cache: on XLA:CPU a
    full-frame sub-step is several fusions (the two divisions are materialized and read by three
    consumers), each a pass over memory. The leak term is computed once outside the loops, as XLA
    hoists it out of `frame_bin`'s rolled scan, so every pixel sees the same float32 operations
    and the results equal that scan's bit for bit. Blocks are sliced and written back in place
    (no stacked loop outputs), so under vmap no batch axis is moved.
    """
    n_sub, h, w = log_frames.shape
    r = row_block(h, rows)
    dt = params.bin_s / n_sub
    leak = params.leak_rate_hz * dt * state.c_on

    def block(i, out):
        rows_of = lambda a: jax.lax.dynamic_slice_in_dim(a, i * r, r, 0)  # noqa: E731
        s, lk = jax.tree.map(rows_of, state), rows_of(leak)

        def body(k, carry):
            s, c = carry
            s, n = _events(params.refractory_s, s, lk, rows_of(log_frames[k]), dt)
            return s, c + n

        s, c = jax.lax.fori_loop(0, n_sub, body, (s, jnp.zeros((r, w), jnp.int32)))
        put = lambda a, u: jax.lax.dynamic_update_slice_in_dim(a, u, i * r, 0)  # noqa: E731
        return put(out[0], s.ref), put(out[1], s.t_since), put(out[2], c)

    init = (jnp.zeros((h, w), jnp.float32), jnp.zeros((h, w), jnp.float32), jnp.zeros((h, w), jnp.int32))
    ref, t, counts = jax.lax.fori_loop(0, h // r, block, init)
    return state._replace(ref=ref, t_since=t), counts


def _finish(params: DVSParams, key: jax.Array, counts: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Add one bin's shot noise to `counts` and pool them into binary input spikes bool[out, out]."""
    k_shot, _ = jax.random.split(key)
    p_shot = 1.0 - jnp.exp(-params.shot_rate_hz * params.bin_s)
    counts = counts + (jax.random.uniform(k_shot, counts.shape) < p_shot).astype(jnp.int32)
    return counts, encode(params, key, counts)


def encode(params: DVSParams, key: jax.Array, counts: jax.Array) -> jax.Array:
    """Pool one bin's events int32[H, W] and rate-code them into input spikes bool[out, out].

    `key` is the bin's key (the one `_finish` gets), so recorded counts give the simulated bin's spikes.
    """
    _, k_spike = jax.random.split(key)
    pooled = params.pool_rows @ counts.astype(jnp.float32) @ params.pool_cols.T
    p_spike = jnp.clip(pooled / params.spike_saturation, 0.0, 1.0)
    return jax.random.uniform(k_spike, pooled.shape) < p_spike


def step(params: DVSParams, state: DVSState, key: jax.Array,
         log_frames: jax.Array) -> tuple[DVSState, jax.Array, jax.Array]:
    """Sense one bin from sub-sample frames `log_frames` f32[n_sub, H, W] evenly spaced over the bin.

    Returns: new state, int32[H, W] events per pixel (ON + OFF + noise), bool[out, out] input spikes.
    """
    return frame_bin(lambda frame: frame, params, state, key, log_frames)


def frame_bin(render: Callable, params: DVSParams, state: DVSState, key: jax.Array,
              poses, unroll: bool | int = True) -> tuple[DVSState, jax.Array, jax.Array]:
    """Render each sub-sample pose with `render(pose) -> f32[H, W]` and sense one bin, like `step`.

    Rendering happens inside the scan, so only one sub-sample frame per trial is live at a time.
    `poses` is any pytree with a leading [n_sub] axis (e.g. robot.camera.Pose). Unrolled by default
    (`dvs.unroll` in configs/scene.toml): XLA:CPU runs a render inside a while loop ~4x slower.
    """
    n_sub = jax.tree_util.tree_leaves(poses)[0].shape[0]
    dt = params.bin_s / n_sub

    def body(carry, pose):
        s, c = carry
        s, n = _substep(params.refractory_s, params.leak_rate_hz, s, render(pose), dt)
        return (s, c + n), None

    (state, counts), _ = jax.lax.scan(body, (state, jnp.zeros(state.ref.shape, jnp.int32)), poses,
                                      unroll=unroll)
    counts, spikes = _finish(params, key, counts)
    return state, counts, spikes


def frame_bin_blocks(render: Callable, params: DVSParams, state: DVSState, key: jax.Array, poses,
                     rows: int = ROWS) -> tuple[DVSState, jax.Array, jax.Array]:
    """`frame_bin` with a rolled sub-sample scan, the sensing done by `sense_blocks`: the same results.

    All n_sub frames are rendered first (a rolled loop writing each into one f32[n_sub, H, W]
    buffer, so vmap moves no axis), so they are live together; for the CPU.
    """
    n_sub = jax.tree_util.tree_leaves(poses)[0].shape[0]

    def draw(k, frames):
        return frames.at[k].set(render(jax.tree.map(lambda a: a[k], poses)))

    frames = jax.lax.fori_loop(0, n_sub, draw, jnp.zeros((n_sub, *state.ref.shape), jnp.float32))
    state, counts = sense_blocks(params, state, frames, rows)
    counts, spikes = _finish(params, key, counts)
    return state, counts, spikes
