"""Procedural four-socket board (USB-A, RJ45, HDMI-A, DisplayPort) as arrays of convex primitives.

The board lies in the world z=0 plane. Each primitive is a convex polygon stored as up to K half-planes
`n . p <= o` (world xy, metres) with a reflectance; primitives are painted in order, later over
earlier, so a socket is: white painted outline ring, metal shell or plastic rim, dark cavity, tongue,
contacts. The scene is data, so rendering (robot/camera.py) is vmappable and needs no mesh.

Grouping: a pixel only ever sees the board rectangle and the primitives of the socket nearest to
it. So besides the flat painting-order arrays (`normals`, `offsets`, `refl`) the board is stored as
two `Layer`s: `base` (the board rectangle, painted everywhere) and `sockets` (one group per socket,
largest first; slot m holds the m-th primitive of the groups that have one, and a pixel of a smaller
group gets a never-satisfied plane there, so the padding paints nothing). The renderer paints, per
pixel, only the group whose centre (`centres`) is nearest: 10 primitives instead of 28.
`make_board` checks that every socket group's primitives, grown by `GROUP_MARGIN_MM`, lie inside
that group's nearest-centre cell, so no other group covers any of that cell; otherwise (sockets too
close for that) `sockets` is one group of all socket primitives in order, i.e. plain painting. In a
layer a group's half-planes are `+-dirs[d] . p <= offset` on a few shared directions (a rectangle's
four sides use two; the values are the flat arrays' bit for bit), so a pixel takes a few dot
products per group, and each slot keeps only the entries some group uses (4 for a rectangle).

Socket dimensions (mm, front view, x to the right, y up) are general industry figures:
USB-A receptacle opening 12.0 x 4.5 with a 10 x 1.9 tongue and four 1.0 mm contacts at 2.5 mm pitch;
RJ45 (8P8C) jack opening 11.7 wide x 13.8 tall including the latch notch; HDMI type A 14.0 x 4.55
with chamfered lower corners; DisplayPort 16.1 x 4.8 with one chamfered corner.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.config import choices, rng

SOCKETS: tuple[str, ...] = ("usb", "ethernet", "hdmi", "displayport")
K_MAX = 6  # half-planes per primitive (hexagon); fewer are padded with never-active planes
_PAD_OFFSET = 1e3  # metres: a padded half-plane 0 . p <= 1e3 is always satisfied
BIG_OFFSET = 1e30  # metres: a layer entry offset of +BIG_OFFSET never binds, -BIG_OFFSET never holds
GROUP_MARGIN_MM = 3.0  # least clearance of a socket group inside its cell: per-socket groups give the
# plain painted image exactly for pixel footprints on the board up to 2 x this (home: 0.16 mm)
Prim = tuple[np.ndarray, np.ndarray, float]  # world half-planes (normals [k, 2], offsets [k] mm), reflectance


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
    thickness_mm: float = dataclasses.field(default=10.0, metadata=rng(1.0, 100.0))  # plate (physics)
    rim_width_mm: float = dataclasses.field(default=2.0, metadata=rng(0.1, 20.0))    # socket perimeter (physics)
    rim_height_mm: float = dataclasses.field(default=1.0, metadata=rng(0.1, 20.0))   # rim standing proud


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


class Layer(NamedTuple):
    """S alternative groups of primitives, largest first, painted slot by slot; a pixel paints one group.

    Primitive m of group s < n_m is the set where `dirs[s, d] . xy <= pos[m][s, d]` and
    `-dirs[s, d] . xy <= neg[m][s, d]` for every d; groups s >= n_m have no primitive m. The array
    shapes (n_m and the entry counts) are all the static structure there is.
    """
    dirs: jax.Array              # f32[S, D, 2] unit directions shared by each group's half-planes
    pos: tuple[jax.Array, ...]   # per slot m, f32[n_m, Dp_m] offsets along +dirs (+BIG_OFFSET: unused)
    neg: tuple[jax.Array, ...]   # per slot m, f32[n_m, Dn_m] offsets along -dirs (+BIG_OFFSET: unused)
    refl: tuple[jax.Array, ...]  # per slot m, f32[n_m] reflectance painted


class Board(NamedTuple):
    """The board as arrays, world frame, metres."""
    normals: jax.Array   # f32[P, K, 2] outward unit normals of each primitive's half-planes
    offsets: jax.Array   # f32[P, K] half-plane offsets: inside where normals . xy <= offsets
    refl: jax.Array      # f32[P] reflectance painted by each primitive (all P, in painting order)
    table: jax.Array     # f32[] reflectance of the z=0 plane off the board
    illum: jax.Array     # f32[] illumination scale
    glare_xy: jax.Array  # f32[G, 2] glare spot centres
    glare_sigma: jax.Array  # f32[G]
    glare_amp: jax.Array    # f32[G] added intensity at the spot centre
    base: Layer             # one group: the primitives painted everywhere (the board rectangle)
    sockets: Layer          # one group per socket, or one group of them all (the fallback)
    centres: jax.Array      # f32[S, 2] group centres: a pixel paints the group of the nearest one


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


def _socket_prims(b: BoardConfig, s: SocketConfig) -> list[Prim]:
    """One socket's primitives in painting order: outline rings (if painted), then its parts."""
    rot, c = _socket_world(b, s)
    hull, parts = _socket_parts(s.kind)
    rings = [(hull, b.outline_gap_mm + b.outline_mm, b.outline_reflectance),
             (hull, b.outline_gap_mm, b.reflectance)] if b.outline_mm > 0 else []
    return [(*_to_world(*_halfplanes(poly, grow), rot, c), refl) for poly, grow, refl in rings + parts]


def _vertices(n: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Corners [k, 2] of the convex polygon `n . p <= o` whose consecutive half-planes meet at a corner."""
    prev = np.roll(np.arange(len(o)), 1)
    return np.linalg.solve(np.stack([n[prev], n], axis=1), np.stack([o[prev], o], axis=1)[..., None])[..., 0]


def _fits(groups: list[list[Prim]], centres: np.ndarray, margin: float) -> bool:
    """Whether every group's polygons, grown by `margin` (mm), lie in the group's nearest-centre cell.

    Then a pixel nearer to another centre is at least `margin` outside each of them, so they cover
    none of it while its footprint is at most 2 x margin: painting only the nearest group is exact.
    """
    for g, prims in enumerate(groups):
        for j, cj in enumerate(centres):
            w = cj - centres[g]
            if j == g:
                continue
            if not w.any():  # two groups at one centre: the later one would never be painted
                return False
            bound = (cj @ cj - centres[g] @ centres[g]) / 2  # nearer to centre g: w . p <= bound
            if any((_vertices(n, o + margin) @ w > bound).any() for n, o, _ in prims):
                return False
    return True


def _directions(prims: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """A group's distinct f32 half-plane normals up to sign, f32[D, 2]; those also seen negated first.

    Equality is exact, so `+-dirs[d] . p` reproduces each plane's `n . p` bit for bit.
    """
    dirs: list[np.ndarray] = []
    negated: list[bool] = []
    for n, _ in prims:
        for v in n:
            i = next((i for i, d in enumerate(dirs) if (d == v).all() or (d == -v).all()), None)
            if i is None:
                dirs.append(v)
                negated.append(False)
            elif (dirs[i] == -v).all():
                negated[i] = True
    order = sorted(range(len(dirs)), key=lambda i: not negated[i])
    return np.array([dirs[i] for i in order], np.float32).reshape(-1, 2)


def _entries(dirs: np.ndarray, n: np.ndarray, o: np.ndarray) -> dict[tuple[int, int], float]:
    """One primitive's half-planes as {(direction index, sign): offset}; the tightest of repeats."""
    out: dict[tuple[int, int], float] = {}
    for v, off in zip(n, o):
        key = next((d, sg) for d in range(len(dirs)) for sg in (1, -1) if (sg * dirs[d] == v).all())
        out[key] = min(float(off), out.get(key, np.inf))
    return out


def _layer(groups: list[list[Prim]]) -> Layer:
    """Pack groups of world primitives (mm), largest group first, into a Layer (metres, f32).

    Slot m holds primitive m of the groups that have one (a prefix, as sizes decrease) and keeps the
    entries along +dirs[d] and -dirs[d] for the d that some of them use; unused entries never bind.
    """
    assert all(len(a) >= len(b) for a, b in itertools.pairwise(groups)), "groups must be largest first"
    f32 = [[(n.astype(np.float32), (o * 1e-3).astype(np.float32)) for n, o, _ in g] for g in groups]
    dirs = [_directions(g) for g in f32]
    ent = [[_entries(d, n, o) for n, o in g] for d, g in zip(dirs, f32)]
    pos, neg, refl = [], [], []
    for m in range(len(groups[0])):
        have = [g for g in ent if m < len(g)]
        used = [key for g in have for key in g[m]]
        tabs = [np.full((len(have), 1 + max([d for d, sg in used if sg == sign], default=-1)), BIG_OFFSET,
                        np.float32) for sign in (1, -1)]
        for i, g in enumerate(have):
            for (d, sg), off in g[m].items():
                tabs[0 if sg > 0 else 1][i, d] = off
        pos.append(jnp.asarray(tabs[0]))
        neg.append(jnp.asarray(tabs[1]))
        refl.append(jnp.asarray([g[m][2] for g in groups if m < len(g)], jnp.float32))
    dir_tab = np.zeros((len(groups), max(len(d) for d in dirs), 2), np.float32)
    for i, d in enumerate(dirs):
        dir_tab[i, :len(d)] = d
    return Layer(jnp.asarray(dir_tab), tuple(pos), tuple(neg), tuple(refl))


def make_board(cfg: SceneConfig) -> Board:
    """Build the board's primitive arrays (world frame, metres) from a validated scene config.

    Sockets become one group each when their groups fit their nearest-centre cells with
    `GROUP_MARGIN_MM` to spare, else a single group of all of them (see the module docstring).
    """
    _check(cfg)
    b = cfg.board
    yaw, centre = _board_pose(b)
    base = [(*_to_world(*_halfplanes(_rect(b.width_mm, b.height_mm)), yaw, centre), b.reflectance)]
    groups = [_socket_prims(b, s) for s in cfg.sockets]
    centres = np.array([_socket_world(b, s)[1] for s in cfg.sockets])
    prims = base + [p for g in groups for p in g]
    if _fits(groups, centres, GROUP_MARGIN_MM):
        order = sorted(range(len(groups)), key=lambda i: -len(groups[i]))  # largest first, for _layer
        sockets, centres = _layer([groups[i] for i in order]), centres[order]
    else:
        sockets, centres = _layer([prims[1:]]), np.zeros((1, 2))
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
        glare_sigma=f32([s.sigma_mm * 1e-3 for s in g]), glare_amp=f32([s.amplitude for s in g]),
        base=_layer([base]), sockets=sockets, centres=f32(centres * 1e-3))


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


def socket_opening_mm(kind: str) -> tuple[float, float]:
    """Width and height (mm, board frame) of a socket kind's opening: the bounding box of its hull."""
    hull = _socket_parts(kind)[0]
    w, h = hull.max(0) - hull.min(0)
    return float(w), float(h)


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
