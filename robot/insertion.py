"""Socket holes as collision boxes, and the classical force-feedback insertion search after first contact.

Paper "Insertion": on the real robot a force-torque actor searches a Gaussian of sigma = 4 mm around the
plug's impact point (70 % inserted within 30 s); the real board's sockets are idealized with 2 mm
tolerances. Here the same search is a plain policy (no network): hold a bounded downward force and move
the tip target through search points in xy until the tip is `insert_depth` below the board surface inside
the target's hole. The search runs as host numpy (native backend) or inside a jitted MJX step. Geometry and policy numbers: `[insertion]` of
configs/robot.toml, docs/robot.md "Insertion".
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.config import choices, rng


@dataclasses.dataclass(frozen=True)
class InsertionConfig:
    """Socket holes (collision) and the search policy; SI units. `enabled = false` leaves the model as without it."""
    enabled: bool = False
    # hole outline: "socket" = each socket's opening (bounding box of its hull) grown by `clearance`
    # per side; "plug" = the plug's footprint grown by `clearance` at every socket (the paper's
    # idealized real board, where any socket takes the RJ45 plug)
    opening: str = dataclasses.field(default="socket", metadata=choices("socket", "plug"))
    clearance: float = dataclasses.field(default=0.002, metadata=rng(0.0, 0.02))  # m per side
    depth: float = dataclasses.field(default=0.015, metadata=rng(0.002, 0.1))     # m, hole floor below z = 0
    table_half: float = dataclasses.field(default=0.2, metadata=rng(0.06, 2.0))   # m, half-size of the holed top
    friction: float = dataclasses.field(default=0.5, metadata=rng(0.0, 5.0))      # plug, shaft and board
    # search (after the first contact)
    search: str = dataclasses.field(default="gaussian", metadata=choices("gaussian", "spiral"))
    sigma: float = dataclasses.field(default=0.004, metadata=rng(0.0, 0.05))      # m, gaussian search std
    dwell: float = dataclasses.field(default=1.0, metadata=rng(0.02, 30.0))       # s per gaussian point
    spiral_pitch: float = dataclasses.field(default=0.001, metadata=rng(1e-4, 0.02))  # m per turn
    spiral_step: float = dataclasses.field(default=0.0005, metadata=rng(1e-4, 0.01))  # m between spiral points
    n_points: int = dataclasses.field(default=64, metadata=rng(1, 100000))
    speed_xy: float = dataclasses.field(default=0.005, metadata=rng(0.0, 0.1))    # m/s, target speed in xy
    speed_z: float = dataclasses.field(default=0.005, metadata=rng(0.0, 0.1))     # m/s, target speed in z
    max_force: float = dataclasses.field(default=10.0, metadata=rng(0.0, 1000.0))  # N, -z push never above
    target_force: float = dataclasses.field(default=3.0, metadata=rng(0.0, 1000.0))  # N, push held
    force_gain: float = dataclasses.field(default=0.001, metadata=rng(0.0, 1.0))  # m/s per N of force error
    engage_depth: float = dataclasses.field(default=0.001, metadata=rng(0.0, 0.05))  # m: below, xy is held
    # m: the tip target never leads the tip by more than this in xy (0: unbounded), so a plug caught on
    # an edge is not wound up against it and does not snap free with a force spike
    max_lead: float = dataclasses.field(default=0.002, metadata=rng(0.0, 0.05))
    insert_depth: float = dataclasses.field(default=0.005, metadata=rng(0.0, 0.1))   # m below z = 0: inserted
    # the policy after contact: "classical" (search_action) or "spiking" (the trained population actor,
    # neurojax.paper.insertion_actor, weights `actor_weights`; "" = the shipped ones); both under `reflexes`
    policy: str = dataclasses.field(default="classical", metadata=choices("classical", "spiking"))
    actor_weights: str = ""
    # keep the trial's camera vibration forces during the search; off by default: they stop at the substep
    # after the first touch (the search uses only the FT sensor, and the white forces, redrawn every 2 ms,
    # make the plug chatter, with ~10 N spikes)
    vibrate: bool = False


# ------------------------------------------------------------------------------------- geometry
def hole_rects(openings: np.ndarray, plug_xy: tuple[float, float], cfg: InsertionConfig) -> np.ndarray:
    """Holes in SOCKETS order, f64[4, 4] rows (cx, cy, sx, sy), world m, from the openings' rows of the same form.

    `plug_xy`: the plug's footprint (m) along world x, y at the home orientation.
    """
    r = np.array(openings, float)
    if cfg.opening == "plug":
        r[:, 2:] = plug_xy
    r[:, 2:] += 2 * cfg.clearance
    return r


def check_holes(holes: np.ndarray, board_size, board_centre, cfg: InsertionConfig) -> None:
    """Raise ValueError if two holes overlap or one leaves the board."""
    lo, hi = holes[:, :2] - holes[:, 2:] / 2, holes[:, :2] + holes[:, 2:] / 2
    b_lo = np.asarray(board_centre) - np.asarray(board_size) / 2
    b_hi = np.asarray(board_centre) + np.asarray(board_size) / 2
    if (lo < b_lo).any() or (hi > b_hi).any():
        raise ValueError(f"insertion.clearance = {cfg.clearance} m puts a socket hole past the board's edge")
    for i in range(len(holes)):
        for j in range(i + 1, len(holes)):
            if (lo[i] < hi[j]).all() and (lo[j] < hi[i]).all():
                raise ValueError(f"insertion.clearance = {cfg.clearance} m makes socket holes {i} and {j} overlap")


def _gaps(lo: float, hi: float, cuts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The parts of [lo, hi] outside the (sorted, disjoint) intervals `cuts`."""
    out, a = [], lo
    for c0, c1 in sorted(cuts):
        if c0 > a:
            out.append((a, c0))
        a = max(a, c1)
    return out + ([(a, hi)] if hi > a else [])


def slab_boxes(holes: np.ndarray, centre, half: float) -> list[tuple[float, float, float, float]]:
    """Axis-aligned boxes (x0, x1, y0, y1), m, tiling the square of half-size `half` around `centre` minus the holes.

    Columns between consecutive hole x-edges, each split in y around the holes that span it.
    """
    cx, cy = centre
    lo, hi = holes[:, :2] - holes[:, 2:] / 2, holes[:, :2] + holes[:, 2:] / 2
    xs = sorted({cx - half, cx + half, *lo[:, 0], *hi[:, 0]})
    boxes = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        mid = (x0 + x1) / 2
        cuts = [(lo[k, 1], hi[k, 1]) for k in range(len(holes)) if lo[k, 0] < mid < hi[k, 0]]
        boxes += [(x0, x1, y0, y1) for y0, y1 in _gaps(cy - half, cy + half, cuts)]
    return boxes


# ------------------------------------------------------------------------------------- search
# The search runs on either backend: host numpy (float64, native) or jax (traced inside the MJX step); each
# function computes with the array module of its inputs.
def _xp(*a):
    return jnp if any(isinstance(x, jax.Array) for x in a) else np


class SearchState(NamedTuple):
    """One insertion search: where it started and the xy points it visits (world m)."""
    centre: np.ndarray   # f[2] impact point (tip xy at the first contact)
    points: np.ndarray   # f[K, 2] search points, visited in order
    period: float        # s spent per point


def search_init(cfg: InsertionConfig, impact_xy, rng_) -> SearchState:
    """The search points around the impact point: the point itself, then gaussian samples (std `sigma`)
    each held `dwell` s, or an Archimedean spiral (`spiral_pitch` per turn) at `spiral_step` spacing.

    rng_: a numpy Generator (host arrays) or a jax PRNG key (jax arrays, traceable).
    """
    n = cfg.n_points
    if cfg.search == "gaussian":
        if isinstance(rng_, np.random.Generator):
            c = np.asarray(impact_xy, float)[:2]
            pts = c + cfg.sigma * rng_.standard_normal((n, 2))
            pts[0] = c
        else:
            c = jnp.asarray(impact_xy)[:2]
            pts = (c + cfg.sigma * jax.random.normal(rng_, (n, 2), c.dtype)).at[0].set(c)
        return SearchState(c, pts, search_period(cfg))
    xp = np if isinstance(rng_, np.random.Generator) else jnp
    c = xp.asarray(impact_xy)[:2] if xp is jnp else np.asarray(impact_xy, float)[:2]
    # arc length of r = b theta (b = pitch / 2 pi) is ~ b theta^2 / 2: equal arc steps at theta_k = sqrt(2 s k / b)
    b = cfg.spiral_pitch / (2 * np.pi)
    th = np.sqrt(2 * cfg.spiral_step * np.arange(n) / b)
    pts = c + xp.asarray((b * th)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1), c.dtype)
    return SearchState(c, pts, search_period(cfg))


def search_period(cfg: InsertionConfig) -> float:
    """Seconds per search point: `dwell` for the gaussian, the time to cover `spiral_step` for the spiral."""
    return cfg.dwell if cfg.search == "gaussian" else cfg.spiral_step / max(cfg.speed_xy, 1e-9)


def search_action(cfg: InsertionConfig, s: SearchState, tip, push, x_des, t, dt: float):
    """Tip velocity command (m/s, world f[3]) of the search at time t (s since the first contact), control period dt.

    push: the step's largest downward FT force (N, `ArmObs.push_max`: the peak, not the last reading,
    since sliding contact makes the force jump within a step).
    z: admittance on the push, v_z = force_gain (target_force - push) downward, limited to
    `speed_z`. xy: the target moves toward the current search point at up to `speed_xy` (never past
    it in one step). Then the `reflexes`.
    """
    xp = _xp(s.points, tip, push, x_des, t)
    vz = -xp.clip(cfg.force_gain * (cfg.target_force - push), -cfg.speed_z, cfg.speed_z)
    k = xp.minimum(xp.floor(xp.asarray(t) / s.period).astype(xp.int32), len(s.points) - 1)
    d = s.points[k] - xp.asarray(x_des)[:2]
    dist = xp.hypot(d[0], d[1])
    far = dist > 0
    safe = xp.where(far, dist, 1.0)
    vxy = xp.where(far, d / safe * xp.minimum(cfg.speed_xy, dist / dt), 0.0)
    return reflexes(cfg, xp.stack([vxy[0], vxy[1], xp.asarray(vz, vxy.dtype)]), tip, push, x_des, dt)


def reflexes(cfg: InsertionConfig, v, tip, push, x_des, dt: float):
    """The reflexes every insertion policy runs under, on its tip velocity v (m/s, f[3]).

    The target's xy stays within `max_lead` of the tip's; once the tip is `engage_depth` below the
    surface (entering a hole) xy holds and, while the push is under `target_force`, the target descends
    at `speed_z`; once the push exceeds `max_force` the target rises at least to the tip's height.
    """
    xp = _xp(v, tip, push, x_des)
    v = xp.asarray(v) if xp is jnp else np.array(v, float)
    tip, x_des = xp.asarray(tip), xp.asarray(x_des)
    vxy, vz = v[:2], v[2]
    if cfg.max_lead > 0:
        lead = x_des[:2] + vxy * dt - tip[:2]
        d = xp.hypot(lead[0], lead[1])
        over = d > cfg.max_lead
        vxy = vxy - xp.where(over, lead * (1 - cfg.max_lead / xp.where(over, d, 1.0)) / dt, 0.0)
    deep = tip[2] < -cfg.engage_depth
    vxy = xp.where(deep, 0.0, vxy)
    vz = xp.where(deep & (push < cfg.target_force), xp.minimum(vz, -cfg.speed_z), vz)
    vz = xp.where(push > cfg.max_force, xp.maximum(cfg.speed_z, (tip[2] - x_des[2]) / dt), vz)
    return xp.stack([vxy[0], vxy[1], xp.asarray(vz, vxy.dtype)])


def inserted(cfg: InsertionConfig, hole, tip):
    """Whether the tip is `insert_depth` below the board surface inside `hole` (cx, cy, sx, sy)."""
    xp = _xp(hole, tip)
    h, p = xp.asarray(hole), xp.asarray(tip)
    return (p[2] < -cfg.insert_depth) & (xp.abs(p[:2] - h[:2]) <= h[2:] / 2).all()
