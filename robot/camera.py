"""Pinhole eye-in-hand camera that renders the procedural socketboard as log intensity.

Defaults model the paper's DVXplorer Micro: 640x480 pixels of 9 um pitch behind a 5.76 mm lens, so
the focal length is 640 px and the horizontal field of view 2*atan(0.5) = 53.1 deg. At the home pose
(100 mm above the board centre, looking straight down) the view covers 100 x 75 mm of the 110 x 85 mm
board: the board fills the view with a 5 mm margin, as in the paper's "socketboard fits perfectly into
the FoV". Camera frame: x = image right, y = image down, z = optical axis; at home the camera x axis
is world +x and camera y is world -y, so world +y is image up. World units are metres.

`render` paints, per pixel, the board rectangle and only the primitives of the socket whose centre is
nearest (`Board.sockets`, `Board.centres`; see robot/socketboard.py): the other sockets cover
nothing there, so the image is that of painting all primitives, at a third of the half-plane tests.
"""
from __future__ import annotations

import dataclasses
import math
from functools import partial
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import config as nconfig
from neurojax.engine.config import choices, rng
from robot import dvs, socketboard
from robot.socketboard import Board, SceneConfig

EPS_I = 1e-3  # intensity floor before the log, so log intensity stays finite


@dataclasses.dataclass(frozen=True)
class OccluderConfig:
    """An image-space box (fractions of width/height) of fixed intensity, e.g. the peg tip in view."""
    x0: float = dataclasses.field(default=0.0, metadata=rng(0.0, 1.0))
    y0: float = dataclasses.field(default=0.0, metadata=rng(0.0, 1.0))
    x1: float = dataclasses.field(default=0.0, metadata=rng(0.0, 1.0))
    y1: float = dataclasses.field(default=0.0, metadata=rng(0.0, 1.0))
    intensity: float = dataclasses.field(default=0.05, metadata=rng(0.0, 100.0))


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """Sensor size, focal length (pixels), home height above the board and off-board background."""
    width: int = dataclasses.field(default=640, metadata=rng(8, 4096))
    height: int = dataclasses.field(default=480, metadata=rng(8, 4096))
    focal_px: float = dataclasses.field(default=640.0, metadata=rng(1.0, 1e5))
    home_height_mm: float = dataclasses.field(default=100.0, metadata=rng(1.0, 5000.0))
    background: float = dataclasses.field(default=0.02, metadata=rng(0.0, 100.0))
    # how a DVS bin is rendered (robot/event_camera.py): auto = the fused Pallas kernel on a GPU, tiles elsewhere
    kernel: str = dataclasses.field(default="auto", metadata=choices("auto", "xla", "tiles", "pallas"))
    occluders: tuple[OccluderConfig, ...] = ()


@dataclasses.dataclass(frozen=True)
class TremorConfig:
    """Camera micro-vibration imitating ocular micro-tremor (paper: bullet vibrator, ~100 Hz)."""
    amplitude_mm: float = dataclasses.field(default=0.2, metadata=rng(0.0, 10.0))
    freq_hz: float = dataclasses.field(default=100.0, metadata=rng(0.0, 10000.0))


@dataclasses.dataclass(frozen=True)
class RigConfig:
    """Everything in configs/scene.toml: scene, camera, tremor and DVS sensor."""
    scene: SceneConfig = dataclasses.field(default_factory=SceneConfig)
    camera: CameraConfig = dataclasses.field(default_factory=CameraConfig)
    tremor: TremorConfig = dataclasses.field(default_factory=TremorConfig)
    dvs: dvs.DVSConfig = dataclasses.field(default_factory=dvs.DVSConfig)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics (pixels) and image-space occluders; sensor size is static."""
    fx: jax.Array          # f32[]
    fy: jax.Array          # f32[]
    cx: jax.Array          # f32[] principal point, pixels from the left edge
    cy: jax.Array          # f32[] principal point, pixels from the top edge
    background: jax.Array  # f32[] intensity of rays that miss the z=0 plane
    occ_box: jax.Array     # f32[O, 4] occluder boxes x0, y0, x1, y1 in pixels
    occ_level: jax.Array   # f32[O] occluder intensity
    width: int = dataclasses.field(metadata=dict(static=True))
    height: int = dataclasses.field(metadata=dict(static=True))


class Pose(NamedTuple):
    """Camera pose in the world frame; add leading axes for sub-samples or trials."""
    pos: jax.Array  # f32[3] optical centre, metres
    rot: jax.Array  # f32[3, 3] columns = camera x, y, z axes in world coordinates


class Tremor(NamedTuple):
    """Micro-vibration of one trial: translation in the camera's xy plane."""
    amp: jax.Array    # f32[] amplitude, metres
    freq: jax.Array   # f32[] Hz
    phase: jax.Array  # f32[2] phase of the x and y components, radians


def load_rig(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> RigConfig:
    """Load configs/scene.toml (or `path`) into a validated `RigConfig`."""
    path = Path(path) if path else nconfig.config_dir() / "scene.toml"
    cfg = nconfig.load(path, RigConfig, overrides)
    socketboard.make_board(cfg.scene)  # raises on a bad socket layout before anything is traced
    return cfg


def make_camera(cfg: CameraConfig) -> Camera:
    """Build the camera's arrays from its config."""
    w, h = cfg.width, cfg.height
    box = np.array([[o.x0 * w, o.y0 * h, o.x1 * w, o.y1 * h] for o in cfg.occluders]).reshape(-1, 4)
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    return Camera(fx=f32(cfg.focal_px), fy=f32(cfg.focal_px), cx=f32(w / 2), cy=f32(h / 2),
                  background=f32(cfg.background), occ_box=f32(box),
                  occ_level=f32([o.intensity for o in cfg.occluders]), width=w, height=h)


# MuJoCo camera frame (x right, y up, looks along -z) -> this module's (x right, y down, z optical axis):
# multiplies the columns of a MuJoCo camera rotation. A MuJoCo camera at the identity looks straight down.
MUJOCO_TO_CAMERA = np.array([1.0, -1.0, -1.0])


def look_down(pos: jax.Array) -> Pose:
    """Pose at `pos` (metres) looking straight down with world +y as image up."""
    return Pose(jnp.asarray(pos, jnp.float32), jnp.diag(jnp.asarray(MUJOCO_TO_CAMERA, jnp.float32)))


def home_pose(cfg: RigConfig) -> Pose:
    """The home pose: `home_height_mm` above the board centre, looking down."""
    b = cfg.scene.board
    return look_down(jnp.array([b.x_mm, b.y_mm, cfg.camera.home_height_mm]) * 1e-3)


def make_tremor(cfg: TremorConfig, key: jax.Array) -> Tremor:
    """A trial's tremor with random phases drawn from `key`."""
    return Tremor(jnp.float32(cfg.amplitude_mm * 1e-3), jnp.float32(cfg.freq_hz),
                  jax.random.uniform(key, (2,), jnp.float32, 0.0, 2 * math.pi))


def tremor_poses(base: Pose, tremor: Tremor, t: jax.Array) -> Pose:
    """Poses of a camera vibrating about `base` at times `t` (f32[n], seconds): Pose with [n] axis."""
    w = 2 * math.pi * tremor.freq * t[:, None] + tremor.phase
    off = tremor.amp * jnp.concatenate([jnp.sin(w), jnp.zeros_like(t)[:, None]], axis=1)
    return Pose(base.pos + off @ base.rot.T, jnp.broadcast_to(base.rot, (t.shape[0], 3, 3)))


def bin_times(t0: jax.Array, n_sub: int, bin_s: float) -> jax.Array:
    """Sub-sample times (s) of the bin that starts at `t0`: f32[n_sub], the last at t0 + bin_s."""
    return t0 + bin_s * (jnp.arange(n_sub, dtype=jnp.float32) + 1) / n_sub


def pixel_grid(cam: Camera) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """Normalised coordinates u f32[1, W], v f32[H, 1] and pixel centres px f32[1, W], py f32[H, 1] of the sensor."""
    px = jnp.arange(cam.width, dtype=jnp.float32)[None, :] + 0.5
    py = jnp.arange(cam.height, dtype=jnp.float32)[:, None] + 0.5
    return (px - cam.cx) / cam.fx, (py - cam.cy) / cam.fy, px, py


def _rays(pose: Pose, u: jax.Array, v: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """World ray direction components (x, y, z) through pixels at normalised (u, v) (camera z = 1).

    Kept as three planes rather than one [..., 3] array so the whole render stays one fusion.
    """
    r = pose.rot
    return tuple(r[i, 0] * u + r[i, 1] * v + r[i, 2] for i in range(3))


def nearest(x: jax.Array, y: jax.Array, centres: jax.Array) -> list[jax.Array]:
    """bool[H, W] per group s: centre s of `centres` f32[S, 2] is a nearest one (`pick` takes the first)."""
    score = [x * c[0] + y * c[1] - 0.5 * (c[0] * c[0] + c[1] * c[1]) for c in centres]  # larger = nearer
    best = score[0]
    for sc in score[1:]:
        best = jnp.maximum(best, sc)
    return [sc >= best for sc in score]


def pick_masked(masks: list[jax.Array], v: jax.Array, default: float | None = None) -> jax.Array:
    """Per pixel, v[s] for the first group s < n whose mask holds (v f32[n] or n scalars), else `default` (or v[n-1]).

    Elementwise selects, not a gather, so the render stays one vectorised fusion.
    """
    n = len(v)
    out = v[n - 1] if default is None else jnp.float32(default)
    for s in reversed(range(n - 1 if default is None else n)):
        out = jnp.where(masks[s], v[s], out)
    return out


def _paint_layer(shade: jax.Array, layer: socketboard.Layer, masks: list[jax.Array], x: jax.Array,
                 y: jax.Array, inv_fp: jax.Array) -> jax.Array:
    """Paint each pixel's group of `layer` over `shade`, slot by slot, with box-filter coverage.

    A primitive's signed distance is the max over its half-planes `+-(dir . xy) - offset`, each
    direction's dot product shared by all of the group's planes along it. Pixels of a group without
    a primitive in the slot get a never-satisfied first plane there: zero coverage, nothing painted.
    """
    pick = partial(pick_masked, masks)
    proj = [x * pick(layer.dirs[:, d, 0]) + y * pick(layer.dirs[:, d, 1]) for d in range(layer.dirs.shape[1])]
    for pos, neg, refl in zip(layer.pos, layer.neg, layer.refl):
        pad = -socketboard.BIG_OFFSET if refl.shape[0] < layer.dirs.shape[0] else None
        planes = [(proj[d], pos[:, d]) for d in range(pos.shape[1])]
        planes += [(-proj[d], neg[:, d]) for d in range(neg.shape[1])]
        sd = None
        for i, (p, off) in enumerate(planes):
            h = p - pick(off, pad if i == 0 else None)
            sd = h if sd is None else jnp.maximum(sd, h)
        cov = jnp.clip(0.5 - sd * inv_fp, 0.0, 1.0)
        shade = shade + cov * (pick(refl) - shade)
    return shade


def render(board: Board, cam: Camera, pose: Pose) -> jax.Array:
    """Render the board seen from `pose` as log intensity f32[H, W], anti-aliased analytically.

    Each pixel ray meets z=0 at world xy; a primitive's signed distance there divided by the pixel
    footprint gives its box-filter coverage, and the primitives are painted in order: the board's
    `base` layer, then the `sockets` group whose centre is nearest (the others cover nothing there;
    see robot/socketboard.py), so a pixel evaluates 10 primitives, not 28. Rays that miss the plane
    (looking up or sideways) get `cam.background`. All loops unroll into one elementwise fusion.
    """
    return render_pixels(board, cam, pose, *pixel_grid(cam))


def render_pixels(board: Board, cam: Camera, pose: Pose, u: jax.Array, v: jax.Array, px: jax.Array,
                  py: jax.Array) -> jax.Array:
    """`render` of any set of pixels: log intensity at normalised (u, v) with centres (px, py) in pixels.

    The four arrays broadcast to the output shape; `pixel_grid(cam)` gives the whole sensor. A pixel's
    value depends only on its own coordinates, so any subset renders bit for bit as in the full image.
    """
    dx, dy, dz = _rays(pose, u, v)
    pz = pose.pos[2]
    hit = (dz < -1e-6) & (pz > 0)
    t = jnp.where(hit, pz / jnp.where(hit, -dz, 1.0), 0.0)
    x = pose.pos[0] + t * dx
    y = pose.pos[1] + t * dy
    norm2 = dx * dx + dy * dy + dz * dz
    cos = jnp.maximum(-dz, 0.1 * jnp.sqrt(norm2))
    inv_fp = cam.fx * cos / jnp.maximum(t * norm2, 1e-9)  # pixels per metre on the board
    shade = jnp.broadcast_to(board.table, x.shape)
    shade = _paint_layer(shade, board.base, [], x, y, inv_fp)
    shade = _paint_layer(shade, board.sockets, nearest(x, y, board.centres), x, y, inv_fp)
    for g in range(board.glare_amp.shape[0]):
        r2 = (x - board.glare_xy[g, 0]) ** 2 + (y - board.glare_xy[g, 1]) ** 2
        shade = shade + board.glare_amp[g] * jnp.exp(-0.5 * r2 / board.glare_sigma[g] ** 2)
    inten = jnp.where(hit, board.illum * shade, cam.background)
    for i in range(cam.occ_level.shape[0]):
        b = cam.occ_box[i]
        inside = jnp.minimum(jnp.minimum(px - b[0], b[2] - px), jnp.minimum(py - b[1], b[3] - py))
        inten = inten + jnp.clip(inside + 0.5, 0.0, 1.0) * (cam.occ_level[i] - inten)
    return jnp.log(inten + EPS_I)


def project(cam: Camera, pose: Pose, pts: jax.Array) -> jax.Array:
    """Pixel coordinates f32[N, 2] (x right, y down) of world points `pts` f32[N, 3] (metres)."""
    pc = (pts - pose.pos) @ pose.rot
    return jnp.stack([cam.fx * pc[:, 0] / pc[:, 2] + cam.cx, cam.fy * pc[:, 1] / pc[:, 2] + cam.cy], 1)


def socket_boxes(cfg: RigConfig, cam: Camera, pose: Pose) -> np.ndarray:
    """Image bounding boxes (x0, y0, x1, y1 pixels, f64[4, 4]) of each socket's region, `SOCKETS` order."""
    corners = socketboard.socket_outlines(cfg.scene)
    pts = np.concatenate([corners.reshape(-1, 2), np.zeros((corners.size // 2, 1))], 1)
    uv = np.asarray(project(cam, pose, jnp.asarray(pts, jnp.float32))).reshape(corners.shape)
    return np.concatenate([uv.min(1), uv.max(1)], 1)
