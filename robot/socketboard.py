"""Procedural four-socket board (USB-A, RJ45, HDMI-A, DisplayPort) as arrays of convex primitives.

The board lies in the world z=0 plane. Each primitive is a convex polygon stored as up to K half-planes
`n . p <= o` (world xy, metres) with a reflectance; primitives are painted in order, later over
earlier, so a socket is: white painted outline ring, metal shell or plastic rim, dark cavity, tongue,
contacts. Rendering (robot/camera.py) evaluates all primitives per pixel, so it is vmappable and needs
no mesh. Socket dimensions (mm, front view, x to the right, y up) are general industry figures:
USB-A receptacle opening 12.0 x 4.5 with a 10 x 1.9 tongue and four 1.0 mm contacts at 2.5 mm pitch;
RJ45 (8P8C) jack opening 11.7 wide x 13.8 tall including the latch notch; HDMI type A 14.0 x 4.55
with chamfered lower corners; DisplayPort 16.1 x 4.8 with one chamfered corner.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.config import choices, rng

SOCKETS: tuple[str, ...] = ("usb", "ethernet", "hdmi", "displayport")
K_MAX = 6  # half-planes per primitive (hexagon); fewer are padded with never-active planes
_PAD_OFFSET = 1e3  # metres: a padded half-plane 0 . p <= 1e3 is always satisfied


@dataclasses.dataclass(frozen=True)
class SocketConfig:
    """One socket on the board: its kind and centre in the board frame (mm, +y = image up)."""
    kind: str = dataclasses.field(metadata=choices(*SOCKETS))
    x_mm: float = dataclasses.field(metadata=rng(-500.0, 500.0))
    y_mm: float = dataclasses.field(metadata=rng(-500.0, 500.0))
    rotation_deg: float = dataclasses.field(default=0.0, metadata=rng(-180.0, 180.0))


@dataclasses.dataclass(frozen=True)
class GlareConfig:
    """A gaussian bright spot on the board (specular reflection of a spot light), board frame."""
    x_mm: float = 0.0
    y_mm: float = 0.0
    sigma_mm: float = dataclasses.field(default=10.0, metadata=rng(0.1, 1000.0))
    amplitude: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))


@dataclasses.dataclass(frozen=True)
class BoardConfig:
    """Board size, pose in the world z=0 plane and paint."""
    width_mm: float = dataclasses.field(default=110.0, metadata=rng(10.0, 2000.0))
    height_mm: float = dataclasses.field(default=85.0, metadata=rng(10.0, 2000.0))
    x_mm: float = 0.0  # board centre, world frame
    y_mm: float = 0.0
    yaw_deg: float = dataclasses.field(default=0.0, metadata=rng(-180.0, 180.0))
    reflectance: float = dataclasses.field(default=0.25, metadata=rng(0.0, 1.0))
    table_reflectance: float = dataclasses.field(default=0.10, metadata=rng(0.0, 1.0))
    outline_mm: float = dataclasses.field(default=0.8, metadata=rng(0.0, 20.0))  # 0 = no paint
    outline_gap_mm: float = dataclasses.field(default=1.5, metadata=rng(0.0, 20.0))
    outline_reflectance: float = dataclasses.field(default=0.85, metadata=rng(0.0, 1.0))
    illumination: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))


def _default_sockets() -> tuple[SocketConfig, ...]:
    return (SocketConfig("usb", 25.0, -18.75), SocketConfig("ethernet", -25.0, -18.75),
            SocketConfig("hdmi", -25.0, 18.75), SocketConfig("displayport", 25.0, 18.75))


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """The socketboard scene: board, socket layout, glare spots and the class the user asks for."""
    board: BoardConfig = dataclasses.field(default_factory=BoardConfig)
    sockets: tuple[SocketConfig, ...] = dataclasses.field(default_factory=_default_sockets)
    glare: tuple[GlareConfig, ...] = ()
    target: str = dataclasses.field(default="usb", metadata=choices(*SOCKETS))


class Board(NamedTuple):
    """The board as arrays, world frame, metres."""
    normals: jax.Array   # f32[P, K, 2] outward unit normals of each primitive's half-planes
    offsets: jax.Array   # f32[P, K] half-plane offsets: inside where normals . xy <= offsets
    refl: jax.Array      # f32[P] reflectance painted by each primitive
    table: jax.Array     # f32[] reflectance of the z=0 plane off the board
    illum: jax.Array     # f32[] illumination scale
    glare_xy: jax.Array  # f32[G, 2] glare spot centres
    glare_sigma: jax.Array  # f32[G]
    glare_amp: jax.Array    # f32[G] added intensity at the spot centre


# Reflectances of the materials (0..1 of the illumination).
_METAL, _CAVITY, _DEEP, _TONGUE, _CONTACT, _BLACK = 0.80, 0.04, 0.10, 0.55, 0.95, 0.08
_RJ_RIM = 0.20


def _rect(w: float, h: float, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    """Counter-clockwise corners (mm) of an axis-aligned w x h rectangle centred at (cx, cy)."""
    x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def _hexagon_chamfer_bottom(w: float, h: float, cw: float, ch: float) -> np.ndarray:
    """HDMI-A outline: w x h with both lower corners chamfered by cw x ch (mm), counter-clockwise."""
    x, y = w / 2, h / 2
    return np.array([[-x + cw, -y], [x - cw, -y], [x, -y + ch], [x, y], [-x, y], [-x, -y + ch]])


def _pentagon_chamfer(w: float, h: float, c: float) -> np.ndarray:
    """DisplayPort outline: w x h with the lower-left corner chamfered by c x c (mm), counter-clockwise."""
    x, y = w / 2, h / 2
    return np.array([[-x + c, -y], [x, -y], [x, y], [-x, y], [-x, -y + c]])


def _halfplanes(poly: np.ndarray, grow: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Half-planes (normals [k,2], offsets [k]) of a counter-clockwise convex polygon grown by `grow`."""
    edge = np.roll(poly, -1, axis=0) - poly
    n = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return n, np.einsum("kd,kd->k", n, poly) + grow


# Each socket kind: (hull polygon used for the painted outline, [(polygon, grow_mm, reflectance)]).
def _socket_parts(kind: str) -> tuple[np.ndarray, list[tuple[np.ndarray, float, float]]]:
    if kind == "usb":
        opening = _rect(12.0, 4.5)
        strips = [(_rect(1.0, 1.4, x, 0.9), 0.0, _CONTACT) for x in (-3.75, -1.25, 1.25, 3.75)]
        return opening, [(opening, 0.35, _METAL), (opening, 0.0, _CAVITY),
                         (_rect(10.0, 1.9, 0.0, 0.9), 0.0, _TONGUE), *strips]
    if kind == "ethernet":
        body, notch = _rect(11.7, 10.3, 0.0, -1.75), _rect(6.0, 3.6, 0.0, 5.1)
        return _rect(11.7, 13.8), [(body, 0.5, _RJ_RIM), (notch, 0.5, _RJ_RIM), (body, 0.0, _DEEP), (notch, 0.0, _DEEP)]
    if kind == "hdmi":
        opening = _hexagon_chamfer_bottom(14.0, 4.55, 1.8, 1.3)
        return opening, [(opening, 0.35, _METAL), (opening, 0.0, _CAVITY),
                         (_rect(10.6, 1.5, 0.0, 0.35), 0.0, _BLACK), (_rect(9.6, 0.35, 0.0, -0.15), 0.0, 0.6)]
    if kind == "displayport":
        opening = _pentagon_chamfer(16.1, 4.8, 1.4)
        return opening, [(opening, 0.35, _METAL), (opening, 0.0, _CAVITY),
                         (_rect(12.0, 1.3, 0.0, 0.3), 0.0, _BLACK), (_rect(10.0, 0.35, 0.0, -0.2), 0.0, 0.6)]
    raise ValueError(f"unknown socket kind {kind!r}; valid: {', '.join(SOCKETS)}")


def _to_world(n: np.ndarray, o: np.ndarray, rot: float, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate half-planes by `rot` radians and move them to centre `c` (same units as `o`)."""
    r = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
    n2 = n @ r.T
    return n2, o + n2 @ c


def _board_pose(cfg: BoardConfig) -> tuple[float, np.ndarray]:
    return math.radians(cfg.yaw_deg), np.array([cfg.x_mm, cfg.y_mm])


def _socket_world(cfg: BoardConfig, s: SocketConfig) -> tuple[float, np.ndarray]:
    """World rotation (rad) and centre (mm) of socket `s` on the board."""
    yaw, centre = _board_pose(cfg)
    r = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    return yaw + math.radians(s.rotation_deg), centre + r @ np.array([s.x_mm, s.y_mm])


def _check(cfg: SceneConfig) -> None:
    kinds = [s.kind for s in cfg.sockets]
    if sorted(kinds) != sorted(SOCKETS):
        raise ValueError(f"scene.sockets must hold each of {', '.join(SOCKETS)} exactly once, got {kinds}")


def make_board(cfg: SceneConfig) -> Board:
    """Build the board's primitive arrays (world frame, metres) from a validated scene config."""
    _check(cfg)
    b = cfg.board
    yaw, centre = _board_pose(b)
    prims: list[tuple[np.ndarray, np.ndarray, float]] = []
    n, o = _halfplanes(_rect(b.width_mm, b.height_mm))
    prims.append((*_to_world(n, o, yaw, centre), b.reflectance))
    for s in cfg.sockets:
        rot, c = _socket_world(b, s)
        hull, parts = _socket_parts(s.kind)
        if b.outline_mm > 0:
            for grow, refl in ((b.outline_gap_mm + b.outline_mm, b.outline_reflectance),
                               (b.outline_gap_mm, b.reflectance)):
                prims.append((*_to_world(*_halfplanes(hull, grow), rot, c), refl))
        for poly, grow, refl in parts:
            prims.append((*_to_world(*_halfplanes(poly, grow), rot, c), refl))
    normals = np.zeros((len(prims), K_MAX, 2))
    offsets = np.full((len(prims), K_MAX), _PAD_OFFSET)
    for i, (n, o, _) in enumerate(prims):
        normals[i, :len(o)], offsets[i, :len(o)] = n, o * 1e-3
    g = cfg.glare
    gxy = np.array([[s.x_mm, s.y_mm] for s in g]).reshape(-1, 2)
    r = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    return Board(
        normals=f32(normals), offsets=f32(offsets), refl=f32([p[2] for p in prims]),
        table=f32(b.table_reflectance), illum=f32(b.illumination),
        glare_xy=f32((centre + gxy @ r.T) * 1e-3).reshape(-1, 2),
        glare_sigma=f32([s.sigma_mm * 1e-3 for s in g]), glare_amp=f32([s.amplitude for s in g]))


def socket_outlines(cfg: SceneConfig) -> np.ndarray:
    """World xy corners (metres) of each socket's outer outline box, f64[4, 4, 2], in `SOCKETS` order.

    A socket's region is its hull grown by the painted outline (or by 1 mm without paint); the
    camera command projects these to image bounding boxes to count events per socket.
    """
    _check(cfg)
    b = cfg.board
    grow = b.outline_gap_mm + b.outline_mm if b.outline_mm > 0 else 1.0
    out = np.zeros((len(SOCKETS), 4, 2))
    for s in cfg.sockets:
        rot, c = _socket_world(b, s)
        hull = _socket_parts(s.kind)[0]
        bb0, bb1 = hull.min(0) - grow, hull.max(0) + grow
        box = _rect(*(bb1 - bb0), *((bb0 + bb1) / 2))
        r = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
        pts = box @ r.T + c
        out[SOCKETS.index(s.kind)] = pts * 1e-3
    return out


def socket_centres(cfg: SceneConfig) -> np.ndarray:
    """World xy centre (metres) of each socket, f64[4, 2], in `SOCKETS` order."""
    _check(cfg)
    out = np.zeros((len(SOCKETS), 2))
    for s in cfg.sockets:
        out[SOCKETS.index(s.kind)] = _socket_world(cfg.board, s)[1] * 1e-3
    return out


def target_index(cfg: SceneConfig) -> int:
    """Index of the requested socket class in `SOCKETS`."""
    return SOCKETS.index(cfg.target)
