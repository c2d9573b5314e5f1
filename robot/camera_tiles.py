"""One DVS bin on the CPU with uniform tiles skipped: the same events as the XLA path, less rendering.

Most of a 640x480 view of the board is plain board: only the tiles over sockets need the per-pixel
render. Per sub-sample, `camera_kernel`'s conservative scalar test (`_tile_uniform`) marks the tiles
whose every pixel provably sees the same painting (all hit the plane or none does, each primitive of
every socket group a pixel may pick has coverage exactly 0 or 1, and those groups paint the same
shade). Such a tile takes the value of one of its pixels rendered by `camera.render_pixels`; since
its coverages are exactly 0 or 1 and its group is the same for every pixel, each pixel's painting is
the same arithmetic on the same numbers, so the value equals `camera.render` at every pixel, bit for
bit. The other tiles are gathered `chunk` tiles at a time and rendered per pixel by
`camera.render_pixels`, in a while loop that runs until all are done (so no capacity can be
exceeded; under vmap it runs as many chunks as the busiest trial needs). Glare spots or occluders
turn the skip off (their intensity varies inside every tile), and the frames are `camera.render`'s.

The sub-samples are rendered in a rolled loop and sensed by `dvs.frame_bin_blocks`, 8 image rows
at a time through the whole bin, so the DVS sub-steps run in cache (BENCHMARKS.md, Event camera);
an unrolled bin would be slower on XLA:CPU, whose fusions of chained sub-steps recompute earlier ones.
"""
from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from robot import camera, camera_kernel, dvs
from robot.camera import Camera, Pose
from robot.socketboard import Board

TILE = (16, 16)  # largest tile (rows, columns); halved until it divides the sensor, as camera_kernel.tile_shape
CHUNK = 4        # tiles rendered per loop pass: a 1/CHUNK share of all tiles


def tile_shape(cam: Camera, tile: tuple[int, int] | None = None) -> tuple[int, int]:
    """Tile (rows, columns) for this camera: `tile` or `TILE`, each side halved until it divides the sensor."""
    most = tile or TILE
    return camera_kernel._side(cam.height, most[0])[0], camera_kernel._side(cam.width, most[1])[0]


def _grid(cam: Camera, tile: tuple[int, int]) -> tuple[int, int]:
    """Number of tile rows and columns covering the sensor (the last ones may stick out)."""
    return -(-cam.height // tile[0]), -(-cam.width // tile[1])


def uniform_masks(board: Board, cam: Camera, poses: Pose, tile: tuple[int, int]) -> jax.Array:
    """bool[n_sub, T] per sub-sample pose and tile (row-major): every pixel of the tile renders the same value."""
    n_sub = poses.pos.shape[0]
    (th, tw), (nty, ntx) = tile, _grid(cam, tile)
    lay = camera_kernel._layout(board, cam, n_sub)
    prm = camera_kernel._pack(board, cam, (0.0, 0.0, 0.0), poses)
    t = jnp.arange(nty * ntx, dtype=jnp.int32)
    get = lambda i: prm[i]  # noqa: E731
    test = lambda k: jax.vmap(lambda t: camera_kernel._tile_uniform(  # noqa: E731
        lay, get, k, (t // ntx) * th, (t % ntx) * tw, th, tw)[0])(t)
    return jnp.stack([test(n * camera_kernel._POSE) for n in range(n_sub)])


def _pixels(cam: Camera, tile: tuple[int, int], idx: jax.Array, size: tuple[int, int] | None = None
            ) -> tuple[jax.Array, ...]:
    """(u, v, px, py) f32[K, *size] of the top-left `size` pixels (default: all) of tiles `idx` int32[K],
    computed as `camera.pixel_grid` computes them."""
    (th, tw), (_, ntx) = tile, _grid(cam, tile)
    sh, sw = size or tile
    rows = (idx // ntx)[:, None, None] * th + jnp.arange(sh, dtype=jnp.int32)[None, :, None]
    cols = (idx % ntx)[:, None, None] * tw + jnp.arange(sw, dtype=jnp.int32)[None, None, :]
    px, py = cols.astype(jnp.float32) + 0.5, rows.astype(jnp.float32) + 0.5
    return (px - cam.cx) / cam.fx, (py - cam.cy) / cam.fy, px, py


def render_tiles(board: Board, cam: Camera, pose: Pose, uniform: jax.Array, tile: tuple[int, int],
                 chunk: int = CHUNK) -> jax.Array:
    """`camera.render` f32[H, W] of one pose, given `uniform` bool[T] from `uniform_masks` for it.

    Uniform tiles take their top-left pixel's value; the others are rendered per pixel, T // chunk
    tiles per pass of a while loop that stops when none is left.
    """
    (th, tw), (nty, ntx) = tile, _grid(cam, tile)
    n = nty * ntx
    k = -(-n // chunk)
    render = partial(camera.render_pixels, board, cam, pose)
    corners = render(*_pixels(cam, tile, jnp.arange(n, dtype=jnp.int32), (1, 1)))
    tiles = jnp.broadcast_to(corners, (n, th, tw))
    todo = jnp.nonzero(~uniform, size=n, fill_value=n)[0]
    todo = jnp.pad(todo, (0, k * chunk - n), constant_values=n)
    n_todo = n - jnp.sum(uniform.astype(jnp.int32))

    def body(carry):
        c, tiles = carry
        idx = jax.lax.dynamic_slice(todo, (c * k,), (k,))
        return c + 1, tiles.at[idx].set(render(*_pixels(cam, tile, idx)), mode="drop")

    _, tiles = jax.lax.while_loop(lambda carry: carry[0] * k < n_todo, body, (jnp.int32(0), tiles))
    img = tiles.reshape(nty, ntx, th, tw).transpose(0, 2, 1, 3).reshape(nty * th, ntx * tw)
    return img[:cam.height, :cam.width]


def frame_bin(board: Board, cam: Camera, params: dvs.DVSParams, state: dvs.DVSState, key: jax.Array,
              poses: Pose, tile: tuple[int, int] | None = None, chunk: int = CHUNK
              ) -> tuple[dvs.DVSState, jax.Array, jax.Array]:
    """`event_camera.frame_bin` with uniform tiles skipped and the DVS in row blocks; the same results."""
    if not camera_kernel._skips(board, cam):
        return dvs.frame_bin_blocks(partial(camera.render, board, cam), params, state, key, poses)
    tile = tile_shape(cam, tile)

    def render(pose: Pose) -> jax.Array:
        uniform = uniform_masks(board, cam, jax.tree.map(lambda a: a[None], pose), tile)[0]
        return render_tiles(board, cam, pose, uniform, tile, chunk)

    return dvs.frame_bin_blocks(render, params, state, key, poses)
