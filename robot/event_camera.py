"""One DVS bin of the rendered socketboard: the XLA renderer, its tile-skipping CPU form or the fused Pallas kernel.

The implementation is a config value (`camera.kernel`), resolved once on the host by `resolve_kernel`
before anything is traced, so a jitted program never consults the environment.
"""
from __future__ import annotations

from functools import partial

import jax

from robot import camera, camera_kernel, camera_tiles, dvs
from robot.camera import Camera, Pose
from robot.socketboard import Board

KERNELS = ("xla", "tiles", "pallas", "pallas-interpret")


def resolve_kernel(choice: str, backend: str | None = None) -> str:
    """`camera.kernel` -> one of KERNELS: auto is pallas on a GPU, tiles elsewhere; pallas off a GPU is interpreted."""
    backend = backend or jax.default_backend()
    if choice not in ("auto", "xla", "tiles", "pallas"):
        raise ValueError(f"camera.kernel = {choice!r}; allowed: auto, xla, tiles, pallas")
    if choice == "auto":
        choice = "pallas" if backend == "gpu" else "tiles"
    return "pallas-interpret" if choice == "pallas" and backend != "gpu" else choice


def frame_bin(board: Board, cam: Camera, params: dvs.DVSParams, state: dvs.DVSState, key: jax.Array,
              poses: Pose, *, kernel: str = "xla", unroll: bool | int = True
              ) -> tuple[dvs.DVSState, jax.Array, jax.Array]:
    """Render and sense one 20 ms bin from `poses` (Pose with [n_sub] axis) with the resolved `kernel`.

    `unroll` applies to xla only: tiles and pallas fix their own loop structure.
    """
    if kernel == "xla":
        return dvs.frame_bin(partial(camera.render, board, cam), params, state, key, poses, unroll)
    if kernel == "tiles":
        return camera_tiles.frame_bin(board, cam, params, state, key, poses)
    if kernel in ("pallas", "pallas-interpret"):
        return camera_kernel.frame_bin(board, cam, params, state, key, poses, unroll,
                                       interpret=kernel == "pallas-interpret")
    raise ValueError(f"kernel {kernel!r}; allowed: {', '.join(KERNELS)}")
