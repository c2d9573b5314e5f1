"""Gated socket event sequences for the classifier, generated with the DVS camera model.

One *scene* is the home-pose view of the socketboard with random pose jitter (a few mm, about a
degree of yaw), a random tremor phase and amplitude, random DVS contrast thresholds (mean and per
pixel mismatch) and shot noise. It is sensed for `bins` 20 ms bins into 80x80 binary spikes
(robot.dvs), and each of its four 40x40 quadrants is one sample of the socket that lies there.
Each sample then gets the gating artefacts of the relational network (paper, Classification
accuracy: "obscuring some of the edges of the socket"): a random disc or box around the socket
centre outside which events are removed, random event dropout, and optionally the temporal
smearing of the RN's gated LIF field (du, dv, vth = 300, 1000, 1; weight 2 from the select field).

Everything is a pure function of integer scene seeds: the scene key is PRNGKey(scene_seed), the
sample augmentation draws from numpy's default_rng([scene_seed, quadrant]). Training scenes use
seeds below HELD_OUT_BASE, held-out scenes seeds from HELD_OUT_BASE up, so they never overlap.
"""
from __future__ import annotations

import dataclasses
import math
from functools import lru_cache
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from robot import dvs
from neurojax.engine.config import rng

CHUNK = 4                  # scenes rendered per jitted call (fixed, so results never depend on n)
HELD_OUT_BASE = 100_000_000
_TRAIN_STRIDE = 1_000_000  # training seed s uses scene seeds s * stride + i


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """Scene randomisation and gating augmentation ([data] in configs/classifier.toml)."""
    bins: int = dataclasses.field(default=16, metadata=rng(1, 1000))          # T, 20 ms bins
    jitter_mm: float = dataclasses.field(default=2.0, metadata=rng(0.0, 20.0))   # xy, uniform +-
    height_mm: float = dataclasses.field(default=3.0, metadata=rng(0.0, 50.0))   # z, uniform +-
    yaw_deg: float = dataclasses.field(default=1.0, metadata=rng(0.0, 10.0))     # uniform +-
    tilt_deg: float = dataclasses.field(default=0.5, metadata=rng(0.0, 10.0))    # uniform +-, x and y
    tremor_spread: float = dataclasses.field(default=0.3, metadata=rng(0.0, 1.0))   # amplitude x U(1-a, 1+a)
    contrast_spread: float = dataclasses.field(default=0.15, metadata=rng(0.0, 0.9))  # c_on/c_off x U(1-a, 1+a)
    mismatch_max: float = dataclasses.field(default=0.08, metadata=rng(0.0, 1.0))   # per-pixel sigma U(0, m)
    shot_rate_max_hz: float = dataclasses.field(default=2.0, metadata=rng(0.0, 1e4))  # U(0, m)
    p_disc: float = dataclasses.field(default=0.4, metadata=rng(0.0, 1.0))   # clip to a disc
    p_box: float = dataclasses.field(default=0.3, metadata=rng(0.0, 1.0))    # clip to a box
    clip_min: float = dataclasses.field(default=0.9, metadata=rng(0.0, 5.0))  # disc radius / box half-size,
    clip_max: float = dataclasses.field(default=1.3, metadata=rng(0.0, 5.0))  # in socket half-extents
    centre_jitter_px: float = dataclasses.field(default=2.0, metadata=rng(0.0, 20.0))  # of the clip window
    shift_px: int = dataclasses.field(default=2, metadata=rng(0, 10))   # crop offset, uniform +-
    dropout_max: float = dataclasses.field(default=0.2, metadata=rng(0.0, 1.0))  # event drop prob U(0, m)
    p_gated_lif: float = dataclasses.field(default=0.5, metadata=rng(0.0, 1.0))  # pass through the RN gated LIF
    # pipeline-like gate (relational.gate_radius): with p_dense keep only a box of half-size
    # U(dense_min, dense_max) px around the densest spot of the socket's events (the DNF peak)
    p_dense: float = dataclasses.field(default=0.0, metadata=rng(0.0, 1.0))
    dense_min: float = dataclasses.field(default=5.0, metadata=rng(0.0, 40.0))
    dense_max: float = dataclasses.field(default=7.0, metadata=rng(0.0, 40.0))


def train_seeds(seed: int, n_scenes: int) -> np.ndarray:
    """Scene seeds of training seed `seed`: seed * 1e6 + i (all below HELD_OUT_BASE)."""
    if not 0 <= seed < HELD_OUT_BASE // _TRAIN_STRIDE or n_scenes > _TRAIN_STRIDE:
        raise ValueError(f"training seed {seed} must be in 0..{HELD_OUT_BASE // _TRAIN_STRIDE - 1} "
                         f"and n_scenes <= {_TRAIN_STRIDE}")
    return seed * _TRAIN_STRIDE + np.arange(n_scenes)


def held_out_seeds(seed: int, n_scenes: int) -> np.ndarray:
    """Held-out scene seeds: HELD_OUT_BASE + seed * 1e6 + i (never used for training)."""
    return HELD_OUT_BASE + train_seeds(seed, n_scenes)


@lru_cache(maxsize=4)
def _sensor(bins: int, rig_path: str | None, unroll: bool = True):
    from robot import camera, event_camera, socketboard

    rig = camera.load_rig(rig_path)
    board = socketboard.make_board(rig.scene)
    cam = camera.make_camera(rig.camera)
    params = dvs.make_params(rig.dvs, cam.height, cam.width)
    home = camera.home_pose(rig)
    kernel = event_camera.resolve_kernel(rig.camera.kernel)
    # which 40x40 quadrant (row, col) of the 80x80 field holds each socket, SOCKETS order
    pts = np.concatenate([socketboard.socket_centres(rig.scene), np.zeros((4, 1))], 1)
    uv = np.asarray(camera.project(cam, home, jnp.asarray(pts, jnp.float32)))
    cx = np.asarray(params.pool_cols) @ np.arange(cam.width) + 0.5   # pooled-cell centres, pixels
    cy = np.asarray(params.pool_rows) @ np.arange(cam.height) + 0.5
    col = np.array([np.argmin(np.abs(cx / np.asarray(params.pool_cols).sum(1) - u)) for u in uv[:, 0]])
    row = np.array([np.argmin(np.abs(cy / np.asarray(params.pool_rows).sum(1) - v)) for v in uv[:, 1]])
    half = rig.dvs.out_size // 2
    quad = np.stack([row // half, col // half], 1)
    if len({tuple(q) for q in quad}) != 4:
        raise ValueError(f"sockets do not lie one per quadrant of the {rig.dvs.out_size}^2 field: {quad.tolist()}")

    def scene(key, cfg_arr):
        jit_xy, jit_z, yaw_max, tilt_max, tr_sp, c_sp, mm_max, shot_max = [cfg_arr[i] for i in range(8)]
        ks = jax.random.split(key, 8)
        u = lambda k, n=(): jax.random.uniform(k, n, jnp.float32, -1.0, 1.0)  # noqa: E731
        off = jnp.concatenate([u(ks[0], (2,)) * jit_xy, u(ks[1], (1,)) * jit_z]) * 1e-3
        yaw = u(ks[2]) * yaw_max * math.pi / 180
        tx, ty = u(ks[3], (2,)) * tilt_max * math.pi / 180
        rz = jnp.array([[jnp.cos(yaw), -jnp.sin(yaw), 0], [jnp.sin(yaw), jnp.cos(yaw), 0], [0, 0, 1.0]])
        rx = jnp.array([[1.0, 0, 0], [0, jnp.cos(tx), -jnp.sin(tx)], [0, jnp.sin(tx), jnp.cos(tx)]])
        ry = jnp.array([[jnp.cos(ty), 0, jnp.sin(ty)], [0, 1.0, 0], [-jnp.sin(ty), 0, jnp.cos(ty)]])
        pose = camera.Pose(home.pos + off, rz @ rx @ ry @ home.rot)
        tremor = camera.make_tremor(rig.tremor, ks[4])
        tremor = tremor._replace(amp=tremor.amp * (1 + u(ks[5]) * tr_sp))
        kc = jax.random.split(ks[6], 4)
        p = params._replace(c_on=params.c_on * (1 + u(kc[0]) * c_sp), c_off=params.c_off * (1 + u(kc[1]) * c_sp),
                            mismatch_sigma=jax.random.uniform(kc[2], (), jnp.float32) * mm_max,
                            shot_rate_hz=jax.random.uniform(kc[3], (), jnp.float32) * shot_max)
        k_init, k_bins = jax.random.split(ks[7])
        start = jax.tree.map(lambda a: a[0], camera.tremor_poses(pose, tremor, jnp.zeros(1)))
        st = dvs.init(k_init, p, camera.render(board, cam, start))
        bin_s, n_sub = rig.dvs.bin_ms * 1e-3, rig.dvs.n_sub

        def body(st, b):
            poses = camera.tremor_poses(pose, tremor, camera.bin_times(b.astype(jnp.float32) * bin_s, n_sub, bin_s))
            st, _, s = event_camera.frame_bin(board, cam, p, st, jax.random.fold_in(k_bins, b), poses,
                                              kernel=kernel, unroll=unroll)
            return st, s

        return jax.lax.scan(body, st, jnp.arange(bins))[1]

    run = jax.jit(jax.vmap(scene, in_axes=(0, None)))
    return run, quad, half


def _cfg_array(cfg: DataConfig) -> jnp.ndarray:
    return jnp.asarray([cfg.jitter_mm, cfg.height_mm, cfg.yaw_deg, cfg.tilt_deg, cfg.tremor_spread,
                        cfg.contrast_spread, cfg.mismatch_max, cfg.shot_rate_max_hz], jnp.float32)


def make_scenes(cfg: DataConfig, seeds, rig_path: str | None = None, unroll: bool = True,
                on_chunk=None) -> np.ndarray:
    """Sense scenes: bool[n, bins, 80, 80] DVS spikes, one scene per integer seed in `seeds`.

    Scenes are rendered CHUNK at a time (the last chunk padded), so a scene's events depend only on
    its seed, never on its neighbours or on n. unroll=False compiles faster and runs slower (tests).
    `on_chunk(k)`, if given, is called with the k scenes each chunk sensed (a progress line).
    """
    run, _, _ = _sensor(cfg.bins, rig_path, unroll)
    seeds = np.asarray(seeds, np.int64).reshape(-1)
    out = []
    for i in range(0, seeds.size, CHUNK):
        chunk = seeds[i:i + CHUNK]
        pad = np.concatenate([chunk, np.repeat(chunk[-1:], CHUNK - chunk.size)])
        keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in pad])
        out.append(np.asarray(run(keys, _cfg_array(cfg)))[:chunk.size])
        if on_chunk is not None:
            on_chunk(chunk.size)
    return np.concatenate(out) if out else np.zeros((0, cfg.bins, 80, 80), bool)


def gated_lif(x: np.ndarray, du: int = 300, dv: int = 1000, vth: int = 1, w: int = 2) -> np.ndarray:
    """Spikes of the RN gated field (Loihi fixed-point LIF, one-step delay) driven by `x` bool[T, ...].

    Input spikes at step t reach u at t + 1 with weight `w` (paper: select field -> gated region 2).
    """
    u = np.zeros(x.shape[1:], np.int64)
    v = np.zeros(x.shape[1:], np.int64)
    out = np.zeros_like(x, bool)
    prev = np.zeros(x.shape[1:], np.int64)
    for t in range(x.shape[0]):
        pu = u * (4096 - (du + 1))
        u = np.sign(pu) * (np.abs(pu) >> 12) + ((w * prev) << 6)
        pv = v * (4096 - dv)
        v = np.clip(np.sign(pv) * (np.abs(pv) >> 12) + u, -(2**23 - 1), 2**23 - 1)
        s = v > (vth << 6)
        v = np.where(s, 0, v)
        out[t] = s
        prev = x[t].astype(np.int64)
    return out


def dense_gate(tot: np.ndarray, half_size: float, jitter=(0, 0), smooth: int = 2) -> np.ndarray:
    """bool mask of the pixels within `half_size` (Chebyshev) of the densest spot of the event counts `tot`.

    The densest spot is the argmax of `tot` box-filtered over (2 smooth + 1)^2 px, a stand-in for the
    selective DNF's peak; the RN's gate dilates that peak by a (2r+1)^2 box (relational.gate_radius).
    """
    H, W = tot.shape
    yy, xx = np.mgrid[:H, :W]
    if not tot.sum():
        return np.ones((H, W), bool)
    c = np.cumsum(np.cumsum(np.pad(tot.astype(np.int64), ((smooth + 1, smooth), (smooth + 1, smooth))), 0), 1)
    k = 2 * smooth + 1
    box = c[k:, k:] - c[:-k, k:] - c[k:, :-k] + c[:-k, :-k]
    py, px = np.unravel_index(int(np.argmax(box)), box.shape)
    py, px = py + int(jitter[0]), px + int(jitter[1])
    return (np.abs(yy - py) <= half_size) & (np.abs(xx - px) <= half_size)


class Artefacts(NamedTuple):
    """One sample's random gating artefacts (`draw_artefacts`), applied by `augment`."""
    shift: tuple[int, int]        # crop offset (dy, dx), px
    clip: str                     # "disc", "box" or "none"
    centre_jitter: tuple[float, float]  # clip window centre offset (dy, dx), px
    scale: float                  # clip radius / half-size in socket half-extents
    stretch: tuple[float, float]  # box half-size factors (y, x); (1, 1) unless clip == "box"
    dense_half: float             # pipeline-like gate half-size, px; nan: no dense gate
    dense_jitter: tuple[int, int]
    drop: float                   # event dropout probability
    keep: np.ndarray              # bool[T, 40, 40] events that survive the dropout
    gated_lif: bool               # passed through the RN gated-field LIF


def draw_artefacts(cfg: DataConfig, scene_seed: int, q: int, shape: tuple[int, int, int]) -> Artefacts:
    """The artefacts of sample (scene_seed, quadrant q) of a bool[T, 40, 40] crop, from default_rng([seed, q])."""
    g = np.random.default_rng([int(scene_seed), int(q)])
    dy, dx = g.integers(-cfg.shift_px, cfg.shift_px + 1, 2)
    r = g.uniform()
    jy, jx = g.uniform(-1, 1, 2) * cfg.centre_jitter_px
    scale = g.uniform(cfg.clip_min, cfg.clip_max)
    clip = "disc" if r < cfg.p_disc else "box" if r < cfg.p_disc + cfg.p_box else "none"
    stretch = (g.uniform(0.85, 1.15), g.uniform(0.85, 1.15)) if clip == "box" else (1.0, 1.0)
    dense_half, dense_jitter = math.nan, (0, 0)
    if cfg.p_dense > 0 and g.uniform() < cfg.p_dense:
        dense_half, dense_jitter = g.uniform(cfg.dense_min, cfg.dense_max), tuple(g.integers(-1, 2, 2))
    drop = g.uniform(0, cfg.dropout_max)
    keep = g.uniform(size=shape) >= drop
    return Artefacts((int(dy), int(dx)), clip, (jy, jx), scale, stretch, dense_half, dense_jitter, drop, keep,
                     bool(g.uniform() < cfg.p_gated_lif))


def augment(cfg: DataConfig, quad: np.ndarray, scene_seed: int, q: int) -> np.ndarray:
    """Crop quadrant q (bool[T, 80, 80] -> bool[T, 40, 40]) and apply the gating artefacts."""
    T, H, W = quad.shape
    half = H // 2
    a = draw_artefacts(cfg, scene_seed, q, (T, half, half))
    x = np.roll(quad, a.shift, axis=(1, 2))
    x = x[:, half // 2:half // 2 + half, half // 2:half // 2 + half]
    # socket centre and extent from its events (the DNF peak sits on the event mass)
    tot = x.sum(0)
    if tot.sum():
        ys, xs = np.nonzero(tot)
        cy, cx = (ys.min() + ys.max()) / 2, (xs.min() + xs.max()) / 2
        hy, hx = (ys.max() - ys.min()) / 2 + 0.5, (xs.max() - xs.min()) / 2 + 0.5
    else:
        cy = cx = (half - 1) / 2
        hy = hx = half / 4
    yy, xx = np.mgrid[:half, :half]
    dy, dx = yy - cy - a.centre_jitter[0], xx - cx - a.centre_jitter[1]
    if a.clip == "disc":
        keep = dy ** 2 + dx ** 2 <= (a.scale * math.hypot(hy, hx)) ** 2
    elif a.clip == "box":
        keep = (np.abs(dy) <= a.scale * hy * a.stretch[0]) & (np.abs(dx) <= a.scale * hx * a.stretch[1])
    else:
        keep = np.ones((half, half), bool)
    if not math.isnan(a.dense_half):
        keep = dense_gate(tot, a.dense_half, a.dense_jitter)
    x = x & keep[None] & a.keep
    return gated_lif(x) if a.gated_lif else x


def _quadrant(scene: np.ndarray, qr: int, qc: int, half: int) -> np.ndarray:
    """The 80x80 window centred on quadrant (qr, qc), edge-padded, so crop shifts stay inside."""
    pad = np.pad(scene, ((0, 0), (half // 2, half // 2), (half // 2, half // 2)))
    r0, c0 = qr * half, qc * half
    return pad[:, r0:r0 + 2 * half, c0:c0 + 2 * half]


_SCENE_FIELDS = ("bins", "jitter_mm", "height_mm", "yaw_deg", "tilt_deg", "tremor_spread", "contrast_spread",
                 "mismatch_max", "shot_rate_max_hz")


def samples_from_scenes(cfg: DataConfig, seeds, scenes: np.ndarray, rig_path: str | None = None,
                        unroll: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Crop and augment sensed scenes bool[n, T, 80, 80] into samples (see `make_dataset`)."""
    _, quad, half = _sensor(cfg.bins, rig_path, unroll)
    xs, ys = [], []
    for s, sc in zip(np.asarray(seeds).reshape(-1), scenes):
        for k in range(4):
            xs.append(augment(cfg, _quadrant(sc, *quad[k], half), int(s), k))
            ys.append(k)
    x = np.stack(xs) if xs else np.zeros((0, cfg.bins, half, half), bool)
    return x, np.asarray(ys, np.int32)


def make_dataset(cfg: DataConfig, seeds, rig_path: str | None = None,
                 unroll: bool = True, on_chunk=None) -> tuple[np.ndarray, np.ndarray]:
    """Samples of the scenes `seeds`: x bool[4n, T, 40, 40] gated socket events, y int32[4n] class.

    Class k is robot.socketboard.SOCKETS[k] (usb, ethernet, hdmi, displayport); sample 4i + k
    is socket k of scene seeds[i].
    """
    return samples_from_scenes(cfg, seeds, make_scenes(cfg, seeds, rig_path, unroll, on_chunk), rig_path, unroll)


def cached_dataset(cfg: DataConfig, seeds, cache_dir=None, rig_path: str | None = None, on_chunk=None):
    """`make_dataset`, with the sensed scenes (the costly part) memoised in `cache_dir` if given."""
    if cache_dir is None:
        return make_dataset(cfg, seeds, rig_path, on_chunk=on_chunk)
    import hashlib
    import json
    from pathlib import Path

    seeds = np.asarray(seeds, np.int64).reshape(-1)
    scene_cfg = {k: getattr(cfg, k) for k in _SCENE_FIELDS}
    tag = json.dumps([scene_cfg, seeds.tolist(), rig_path], sort_keys=True)
    path = Path(cache_dir) / f"raw_{hashlib.sha1(tag.encode()).hexdigest()[:16]}.npz"
    if path.is_file():
        scenes = np.load(path)["scenes"]
        if on_chunk is not None:
            on_chunk(len(scenes))
    else:
        scenes = make_scenes(cfg, seeds, rig_path, on_chunk=on_chunk)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, scenes=scenes)
    return samples_from_scenes(cfg, seeds, scenes, rig_path)
