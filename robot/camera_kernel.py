"""Fused Pallas kernel for one DVS bin: all sub-sample renders and DVS sub-steps per pixel tile.

`event_camera.frame_bin` with kernel xla renders each sub-sample frame with XLA and runs `dvs._substep` after it. Here one
program of a `pl.pallas_call` grid owns a tile of pixels for the whole bin: it keeps the tile's DVS
state in registers across the `n_sub` sub-samples and writes only the new reference, the time since
the last event and the int32 event counts. The per-pixel render repeats `camera.render` operation
for operation (the board's small arrays are one packed f32 input, read as scalars at static
offsets, so one compiled kernel serves every board of the same shapes) and calls `dvs._substep`.

Uniform tiles are skipped. The pixel-to-board map is projective, so every pixel centre of a tile
meets the board inside the box around its four corner pixels' board points. Per sub-sample, scalar
tests on that box decide whether every pixel hits the plane (or none does), every socket group a
pixel may pick (`camera.nearest`) has each primitive's coverage saturated at exactly 0 or 1, and
those groups paint the same shade. Then the tile's log intensity is one constant computed with the
same painting arithmetic on cov in {0, 1}, so it equals the per-pixel render bit for bit; otherwise
the tile runs the per-pixel render. Glare spots and occluders (static shapes) turn the skip off.
"""
from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import pallas as pl
from jax.experimental.pallas import triton as pltriton

from robot import dvs
from robot import camera, socketboard
from robot.camera import Camera, Pose
from robot.socketboard import Board, Layer

TILE = (32, 32)  # largest tile (rows, columns): powers of two, as Triton blocks must be
_POSE = 12  # packed floats per sub-sample pose: position (3), rotation row-major (9)
_HIT_Z = 1e-6  # camera.render's ray test: a ray hits the plane where its dz < -_HIT_Z
_INV_SAFETY = 0.9  # the footprint bound uses 0.9 x the corners' least pixels-per-metre
_REL = 1e-5  # relative rounding slack of board points and scores (f32 eps is 6e-8)
_0, _1 = np.float32(0), np.float32(1)  # strongly typed: Triton's select lowering mistypes weak literals


class _Slot(NamedTuple):
    """Packed offsets of one layer slot: its groups' +dir and -dir offsets and reflectances."""
    n: int
    pos: int
    n_pos: int
    neg: int
    n_neg: int
    refl: int


class _LayerAt(NamedTuple):
    """Packed offsets of a `Layer`: directions f32[S, D, 2] and its slots."""
    n_groups: int
    n_dirs: int
    dirs: int
    slots: tuple[_Slot, ...]


class _Layout(NamedTuple):
    """Where each scalar lives in the packed parameter vector (all static)."""
    n_sub: int
    cam: int        # fx, fy, cx, cy, background
    occ: int        # O x (x0, y0, x1, y1), then O levels
    n_occ: int
    dvs: int        # refractory_s, leak_rate_hz, dt
    board: int      # table, illum
    glare: int      # G x (x, y), then G sigmas, then G amplitudes
    n_glare: int
    centres: int    # S x (x, y)
    base: _LayerAt
    sockets: _LayerAt
    size: int       # padded to a power of two


def _layer_at(layer: Layer, start: int) -> tuple[_LayerAt, int]:
    """Layout of `layer` packed from `start`, and the offset after it."""
    s, d = layer.dirs.shape[:2]
    k, slots = start + s * d * 2, []
    for pos, neg, refl in zip(layer.pos, layer.neg, layer.refl):
        n = refl.shape[0]
        slots.append(_Slot(n, k, pos.shape[1], k + pos.size, neg.shape[1], k + pos.size + neg.size))
        k += pos.size + neg.size + n
    return _LayerAt(s, d, start, tuple(slots)), k


def _layout(board: Board, cam: Camera, n_sub: int) -> _Layout:
    """The packed layout for these shapes (`_pack` writes it)."""
    n_occ, n_glare = cam.occ_level.shape[0], board.glare_amp.shape[0]
    occ = n_sub * _POSE + 5
    dvs_at = occ + 5 * n_occ
    glare = dvs_at + 5
    centres = glare + 4 * n_glare
    base, k = _layer_at(board.base, centres + board.centres.size)
    sockets, k = _layer_at(board.sockets, k)
    return _Layout(n_sub, n_sub * _POSE, occ, n_occ, dvs_at, dvs_at + 3, glare, n_glare, centres, base,
                   sockets, int(2 ** np.ceil(np.log2(k))))


def _pack(board: Board, cam: Camera, sensor: tuple, poses: Pose) -> jax.Array:
    """Everything the kernel reads but the per-pixel state, as one f32 vector in `_layout` order.

    `sensor` is (refractory_s, leak_rate_hz, dt), the scalars `dvs._substep` uses.
    """
    lay = _layout(board, cam, poses.pos.shape[0])
    parts = [jnp.concatenate([poses.pos, poses.rot.reshape(-1, 9)], 1),
             jnp.stack([cam.fx, cam.fy, cam.cx, cam.cy, cam.background]), cam.occ_box, cam.occ_level,
             jnp.stack([*sensor, board.table, board.illum]),
             board.glare_xy, board.glare_sigma, board.glare_amp, board.centres]
    for layer in (board.base, board.sockets):
        parts.append(layer.dirs)
        for pos, neg, refl in zip(layer.pos, layer.neg, layer.refl):
            parts += [pos, neg, refl]
    flat = jnp.concatenate([jnp.ravel(p).astype(jnp.float32) for p in parts])
    return jnp.pad(flat, (0, lay.size - flat.shape[0]))


def _dirs(get, la: _LayerAt, s: int) -> list[tuple]:
    """Group s's direction vectors (x, y) as scalars."""
    return [(get(la.dirs + (s * la.n_dirs + d) * 2), get(la.dirs + (s * la.n_dirs + d) * 2 + 1))
            for d in range(la.n_dirs)]


def _planes(get, sl: _Slot, s: int) -> list[tuple[int, int, jax.Array]]:
    """Group s's half-planes of slot `sl` as (sign, direction, offset), `camera._paint_layer` order."""
    return ([(1, d, get(sl.pos + s * sl.n_pos + d)) for d in range(sl.n_pos)]
            + [(-1, d, get(sl.neg + s * sl.n_neg + d)) for d in range(sl.n_neg)])


def _paint_layer(get, la: _LayerAt, shade, masks: list, x, y, inv_fp):
    """`camera._paint_layer` on packed scalars: the same operations in the same order."""
    pick = partial(camera.pick_masked, masks)
    dirs = [_dirs(get, la, s) for s in range(la.n_groups)]
    proj = [x * pick([dirs[s][d][0] for s in range(la.n_groups)])
            + y * pick([dirs[s][d][1] for s in range(la.n_groups)]) for d in range(la.n_dirs)]
    for sl in la.slots:
        pad = -socketboard.BIG_OFFSET if sl.n < la.n_groups else None
        per = [_planes(get, sl, s) for s in range(sl.n)]
        sd = None
        for i, (sign, d, _) in enumerate(per[0]):
            h = (proj[d] if sign > 0 else -proj[d]) - pick([p[i][2] for p in per], pad if i == 0 else None)
            sd = h if sd is None else jnp.maximum(sd, h)
        cov = jnp.clip(0.5 - sd * inv_fp, 0.0, 1.0)
        shade = shade + cov * (pick([get(sl.refl + s) for s in range(sl.n)]) - shade)
    return shade


def _pose(get, k: jax.Array) -> tuple[list, list]:
    """Position [3] and rotation rows [3][3] of the packed pose starting at `k`."""
    return [get(k + c) for c in range(3)], [[get(k + 3 + 3 * a + b) for b in range(3)] for a in range(3)]


def _render(lay: _Layout, get, k: jax.Array, u, v, px, py):
    """`camera.render` of the pixels at normalised (u, v), pixel centres (px, py): log intensity."""
    pos, r = _pose(get, k)
    fx, bg = get(lay.cam), get(lay.cam + 4)
    dx, dy, dz = (r[i][0] * u + r[i][1] * v + r[i][2] for i in range(3))
    pz = pos[2]
    hit = (dz < -_HIT_Z) & (pz > 0)
    t = jnp.where(hit, pz / jnp.where(hit, -dz, _1), _0)
    x = pos[0] + t * dx
    y = pos[1] + t * dy
    norm2 = dx * dx + dy * dy + dz * dz
    cos = jnp.maximum(-dz, 0.1 * jnp.sqrt(norm2))
    inv_fp = fx * cos / jnp.maximum(t * norm2, 1e-9)
    shade = jnp.broadcast_to(get(lay.board), x.shape)
    shade = _paint_layer(get, lay.base, shade, [], x, y, inv_fp)
    s = lay.sockets.n_groups
    centres = [(get(lay.centres + 2 * i), get(lay.centres + 2 * i + 1)) for i in range(s)]
    shade = _paint_layer(get, lay.sockets, shade, camera.nearest(x, y, centres), x, y, inv_fp)
    g = lay.n_glare
    for i in range(g):
        gx, gy = get(lay.glare + 2 * i), get(lay.glare + 2 * i + 1)
        r2 = (x - gx) ** 2 + (y - gy) ** 2
        shade = shade + get(lay.glare + 4 * g + i) * jnp.exp(-0.5 * r2 / get(lay.glare + 2 * g + i) ** 2)
    inten = jnp.where(hit, get(lay.board + 1) * shade, bg)
    for i in range(lay.n_occ):
        b = [get(lay.occ + 4 * i + c) for c in range(4)]
        inside = jnp.minimum(jnp.minimum(px - b[0], b[2] - px), jnp.minimum(py - b[1], b[3] - py))
        inten = inten + jnp.clip(inside + 0.5, 0.0, 1.0) * (get(lay.occ + 4 * lay.n_occ + i) - inten)
    return jnp.log(inten + camera.EPS_I)


def _saturated(get, la: _LayerAt, s: int, shade, box, margin):
    """Paint group s of `la` over the scalar `shade` on a board box where every primitive's coverage
    is provably 0 or 1; returns (whether it is, shade painted with those coverages)."""
    xc, yc, wx, wy = box
    dirs = _dirs(get, la, s)
    ctr = [a * xc + b * yc for a, b in dirs]
    rad = [jnp.abs(a) * wx + jnp.abs(b) * wy for a, b in dirs]
    ok = jnp.bool_(True)
    for sl in la.slots:
        if s >= sl.n:
            continue  # no primitive here: the padded plane gives cov = 0, shade unchanged
        outside, inside = jnp.bool_(False), jnp.bool_(True)
        for sign, d, off in _planes(get, sl, s):
            mid = sign * ctr[d] - off
            outside = outside | (mid - rad[d] >= margin)
            inside = inside & (mid + rad[d] <= -margin)
        ok = ok & (outside | inside)
        cov = jnp.where(inside, _1, _0)
        shade = shade + cov * (get(sl.refl + s) - shade)
    return ok, shade


def _candidates(get, lay: _Layout, box) -> list:
    """bool per socket group: some pixel of the box might pick it (no other group is surely nearer)."""
    xc, yc, wx, wy = box
    n = lay.sockets.n_groups
    c = [(get(lay.centres + 2 * i), get(lay.centres + 2 * i + 1)) for i in range(n)]
    k = [-0.5 * (a * a + b * b) for a, b in c]
    xm, ym = jnp.abs(xc) + wx, jnp.abs(yc) + wy
    out = []
    for s in range(n):
        dominated = jnp.bool_(False)
        for j in range(n):
            if j == s:
                continue
            d0, d1 = c[j][0] - c[s][0], c[j][1] - c[s][1]
            lo = d0 * xc + d1 * yc + (k[j] - k[s]) - (jnp.abs(d0) * wx + jnp.abs(d1) * wy)
            tol = _REL * ((jnp.abs(c[j][0]) + jnp.abs(c[s][0])) * xm + (jnp.abs(c[j][1]) + jnp.abs(c[s][1])) * ym
                          + jnp.abs(k[j]) + jnp.abs(k[s]))
            dominated = dominated | (lo > tol)
        out.append(~dominated)
    return out


def _tile_uniform(lay: _Layout, get, k: jax.Array, i0, j0, th: int, tw: int):
    """(uniform, log intensity) of the th x tw tile at pixel (row i0, column j0) for the pose at k.

    uniform means every pixel's `_render` value is provably the returned scalar, bit for bit.
    """
    pos, r = _pose(get, k)
    fx, fy, cx, cy, bg = (get(lay.cam + c) for c in range(5))
    i0, j0 = jnp.asarray(i0, jnp.float32), jnp.asarray(j0, jnp.float32)
    us = [(j0 + 0.5 - cx) / fx, (j0 + (tw - 1) + 0.5 - cx) / fx]
    vs = [(i0 + 0.5 - cy) / fy, (i0 + (th - 1) + 0.5 - cy) / fy]
    pz = pos[2]
    xs, ys, dzs, invs = [], [], [], []
    for u in us:
        for v in vs:
            dx, dy, dz = (r[i][0] * u + r[i][1] * v + r[i][2] for i in range(3))
            t = pz / jnp.where(dz < 0, -dz, _1)
            norm2 = dx * dx + dy * dy + dz * dz
            xs.append(pos[0] + t * dx)
            ys.append(pos[1] + t * dy)
            dzs.append(dz)
            invs.append(fx * jnp.maximum(-dz, 0.1 * jnp.sqrt(norm2)) / jnp.maximum(t * norm2, 1e-9))
    mx = lambda a: jnp.maximum(jnp.maximum(a[0], a[1]), jnp.maximum(a[2], a[3]))
    mn = lambda a: jnp.minimum(jnp.minimum(a[0], a[1]), jnp.minimum(a[2], a[3]))
    slack_z = _REL * (1 + jnp.abs(us[0]) + jnp.abs(us[1]) + jnp.abs(vs[0]) + jnp.abs(vs[1]))
    all_hit = (mx(dzs) < -_HIT_Z - slack_z) & (pz > 1e-6)
    none_hit = (mn(dzs) >= -_HIT_Z + slack_z) | (pz <= 0)
    x0, x1, y0, y1 = mn(xs), mx(xs), mn(ys), mx(ys)
    slack = 1e-7 + _REL * jnp.maximum(jnp.maximum(jnp.maximum(jnp.abs(x0), jnp.abs(x1)),
                                                  jnp.maximum(jnp.abs(y0), jnp.abs(y1))),
                                      jnp.maximum(jnp.abs(pos[0]), jnp.abs(pos[1])))
    box = ((x0 + x1) * 0.5, (y0 + y1) * 0.5, (x1 - x0) * 0.5 + slack, (y1 - y0) * 0.5 + slack)
    margin = 0.5 / (_INV_SAFETY * mn(invs))
    ok, shade = _saturated(get, lay.base, 0, get(lay.board), box, margin)
    cand = _candidates(get, lay, box)
    sat = [jax.lax.cond(c, partial(_saturated, get, lay.sockets, s, shade, box, margin),
                        lambda c=c: (c, shade)) for s, c in enumerate(cand)]  # out of reach: masked below
    shade = camera.pick_masked(cand, [sh for _, sh in sat])
    for c, (sat_s, sh) in zip(cand, sat):
        ok = ok & (~c | (sat_s & (sh == shade)))
    hit_value = jnp.log(get(lay.board + 1) * shade + camera.EPS_I)
    miss_value = jnp.log(bg + camera.EPS_I)
    return (all_hit & ok) | none_hit, jnp.where(none_hit, miss_value, hit_value)


def _kernel(lay: _Layout, skip: bool, prm_ref, ref_ref, ts_ref, con_ref, coff_ref, ref_out, ts_out, cnt_out):
    """One tile, one bin: n_sub renders (uniform tiles as one constant) and DVS sub-steps in registers."""
    th, tw = ref_ref.shape
    get = lambda k: prm_ref[k]
    i0, j0 = pl.program_id(0) * th, pl.program_id(1) * tw
    rows = (jax.lax.broadcasted_iota(jnp.int32, (th, tw), 0) + i0).astype(jnp.float32)
    cols = (jax.lax.broadcasted_iota(jnp.int32, (th, tw), 1) + j0).astype(jnp.float32)
    fx, fy, cx, cy = (get(lay.cam + c) for c in range(4))
    u, v = (cols + 0.5 - cx) / fx, (rows + 0.5 - cy) / fy
    px, py = cols + 0.5, rows + 0.5
    refractory_s, leak_rate_hz, dt = (get(lay.dvs + c) for c in range(3))
    c_on, c_off = con_ref[...], coff_ref[...]

    def body(n, carry):
        ref, t_since, counts = carry
        k = n * _POSE
        per_pixel = lambda: _render(lay, get, k, u, v, px, py)
        if skip:
            uniform, value = _tile_uniform(lay, get, k, i0, j0, th, tw)
            log_i = jax.lax.cond(uniform, lambda: jnp.full((th, tw), value, jnp.float32), per_pixel)
        else:
            log_i = per_pixel()
        s, events = dvs._substep(refractory_s, leak_rate_hz, dvs.DVSState(ref, t_since, c_on, c_off), log_i, dt)
        return s.ref, s.t_since, counts + events

    init = (ref_ref[...], ts_ref[...], jnp.zeros((th, tw), jnp.int32))
    ref, t_since, counts = jax.lax.fori_loop(0, lay.n_sub, body, init)
    ref_out[...] = ref
    ts_out[...] = t_since
    cnt_out[...] = counts


def _side(n: int, most: int) -> tuple[int, int]:
    """Tile side (a power of two <= most, >= 8 unless n is smaller) and n padded to a multiple of it."""
    side = most
    while side > 8 and n % side:
        side //= 2
    side = min(side, int(2 ** np.ceil(np.log2(n))))
    return side, -(-n // side) * side


def tile_shape(cam: Camera, tile: tuple[int, int] | None = None) -> tuple[int, int]:
    """Tile (rows, columns) used for this camera: `TILE` halved until it divides the sensor."""
    return tile or (_side(cam.height, TILE[0])[0], _side(cam.width, TILE[1])[0])


def _skips(board: Board, cam: Camera) -> bool:
    """Whether uniform tiles may be skipped: not with glare spots or image-space occluders."""
    return board.glare_amp.shape[0] == 0 and cam.occ_level.shape[0] == 0


def uniform_tiles(board: Board, cam: Camera, pose: Pose, tile: tuple[int, int] | None = None
                  ) -> tuple[jax.Array, jax.Array]:
    """Per tile of one pose: (bool[nty, ntx] the kernel skips it, f32[nty, ntx] its constant log intensity)."""
    th, tw = tile_shape(cam, tile)
    hp, wp = -(-cam.height // th) * th, -(-cam.width // tw) * tw
    poses = jax.tree.map(lambda a: a[None], pose)
    lay = _layout(board, cam, 1)
    prm = _pack(board, cam, (0.0, 0.0, 0.0), poses)
    i0, j0 = jnp.meshgrid(jnp.arange(0, hp, th), jnp.arange(0, wp, tw), indexing="ij")
    test = jax.vmap(lambda i, j: _tile_uniform(lay, lambda k: prm[k], jnp.int32(0), i, j, th, tw))
    mask, value = test(i0.ravel(), j0.ravel())
    return (mask & _skips(board, cam)).reshape(i0.shape), value.reshape(i0.shape)


def render_pixels(board: Board, cam: Camera, pose: Pose) -> jax.Array:
    """The kernel's per-pixel render of one pose over the whole sensor, f32[H, W] (no skipping)."""
    poses = jax.tree.map(lambda a: a[None], pose)
    lay = _layout(board, cam, 1)
    prm = _pack(board, cam, (0.0, 0.0, 0.0), poses)
    rows = jnp.arange(cam.height, dtype=jnp.int32)[:, None].astype(jnp.float32) + jnp.zeros((1, cam.width))
    cols = jnp.arange(cam.width, dtype=jnp.int32)[None, :].astype(jnp.float32) + jnp.zeros((cam.height, 1))
    u, v = (cols + 0.5 - cam.cx) / cam.fx, (rows + 0.5 - cam.cy) / cam.fy
    return _render(lay, lambda k: prm[k], jnp.int32(0), u, v, cols + 0.5, rows + 0.5)


def frame_bin(board: Board, cam: Camera, params: dvs.DVSParams, state: dvs.DVSState, key: jax.Array,
              poses: Pose, unroll: bool | int | None = None, interpret: bool = False,
              tile: tuple[int, int] | None = None) -> tuple[dvs.DVSState, jax.Array, jax.Array]:
    """`event_camera.frame_bin` as one fused Pallas kernel (`unroll` is ignored: the bin is one kernel).

    `interpret` runs it in Pallas's interpreter (CPU tests); `tile` overrides `tile_shape`.
    """
    del unroll
    n_sub = poses.pos.shape[0]
    lay = _layout(board, cam, n_sub)
    prm = _pack(board, cam, (params.refractory_s, params.leak_rate_hz, params.bin_s / n_sub), poses)
    th, tw = tile_shape(cam, tile)
    h, w = cam.height, cam.width
    hp, wp = -(-h // th) * th, -(-w // tw) * tw
    pad = lambda a: jnp.pad(a, ((0, hp - h), (0, wp - w)), mode="edge")
    spec = pl.BlockSpec((th, tw), lambda i, j: (i, j))
    f32 = jax.ShapeDtypeStruct((hp, wp), jnp.float32)
    ref, t_since, counts = pl.pallas_call(
        partial(_kernel, lay, _skips(board, cam)),
        out_shape=(f32, f32, jax.ShapeDtypeStruct((hp, wp), jnp.int32)),
        grid=(hp // th, wp // tw),
        in_specs=[pl.BlockSpec((lay.size,), lambda i, j: (0,))] + [spec] * 4,
        out_specs=(spec, spec, spec),
        interpret=interpret,
        compiler_params=pltriton.CompilerParams(num_warps=4, num_stages=1),
        name="dvs_frame_bin",
    )(prm, *(pad(a) for a in (state.ref, state.t_since, state.c_on, state.c_off)))
    crop = lambda a: a[:h, :w]
    counts, spikes = dvs._finish(params, key, crop(counts))
    return state._replace(ref=crop(ref), t_since=crop(t_since)), counts, spikes
