"""Event frames per second: one 20 ms DVS bin (render n_sub sub-samples at 640x480 + DVS + 80x80 pooling), batch B.

Usage: python benchmarks/bench_camera.py --batch 1 [--reps 5] [--no-unroll] [--render-only] [--kernel xla|tiles|pallas]
Prints one JSON line; compile time is reported apart from the steady-state time. --render-only times
one 640x480 `render` alone (board compiled in, pose a jit argument, as for the robot's camera).
--kernel picks the bin's implementation (`camera.kernel`, robot/event_camera.py; auto is pallas on a GPU,
tiles elsewhere; pallas off GPU runs interpreted, slowly).
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp

from robot import dvs
from robot import camera as C
from robot import event_camera as E
from robot import socketboard as S


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--no-unroll", action="store_true", help="keep the sub-sample scan rolled")
    ap.add_argument("--set", action="append", default=[], help="config override, e.g. dvs.n_sub=10")
    ap.add_argument("--render-only", action="store_true", help="time one render, no DVS")
    ap.add_argument("--kernel", choices=("auto", "xla", "tiles", "pallas"), default="auto",
                    help="DVS bin implementation (camera.kernel): auto = pallas on a GPU, tiles elsewhere")
    a = ap.parse_args()
    cfg = C.load_rig(overrides=a.set)
    kernel = E.resolve_kernel(a.kernel)
    board, cam = S.make_board(cfg.scene), C.make_camera(cfg.camera)
    if a.render_only:
        render_only(board, cam, C.home_pose(cfg), a.reps)
        return
    params = dvs.make_params(cfg.dvs, cam.height, cam.width)
    home, n_sub, bin_s = C.home_pose(cfg), cfg.dvs.n_sub, cfg.dvs.bin_ms * 1e-3
    keys = jax.random.split(jax.random.PRNGKey(0), a.batch)

    def trial_init(key):
        tremor = C.make_tremor(cfg.tremor, key)
        start = jax.tree.map(lambda x: x[0], C.tremor_poses(home, tremor, jnp.zeros(1)))
        return tremor, dvs.init(key, params, C.render(board, cam, start))

    def trial_bin(tremor, state, key, t0):
        poses = C.tremor_poses(home, tremor, C.bin_times(t0, n_sub, bin_s))
        return E.frame_bin(board, cam, params, state, key, poses, kernel=kernel, unroll=not a.no_unroll)

    tremors, states = jax.jit(jax.vmap(trial_init))(keys)
    run = jax.jit(jax.vmap(trial_bin, (0, 0, 0, None)))
    t = time.perf_counter()
    compiled = run.lower(tremors, states, keys, jnp.float32(0)).compile()
    compile_s = time.perf_counter() - t
    out = compiled(tremors, states, keys, jnp.float32(0))
    jax.block_until_ready(out)
    t = time.perf_counter()
    for r in range(a.reps):
        states, counts, spikes = compiled(tremors, out[0], keys, jnp.float32((r + 1) * bin_s))
        out = (states, counts, spikes)
    jax.block_until_ready(out)
    per_call = (time.perf_counter() - t) / a.reps
    print(json.dumps({
        "bench": "camera_bin", "device": str(jax.devices()[0]), "jax": jax.__version__,
        "batch": a.batch, "width": cam.width, "height": cam.height, "n_sub": n_sub,
        "primitives": int(board.refl.shape[0]), "unroll": not a.no_unroll, "kernel": kernel,
        "reps": a.reps,
        "compile_s": round(compile_s, 2), "s_per_call": round(per_call, 5),
        "frames_per_s": round(a.batch / per_call, 2), "events_per_frame": float(counts.sum() / a.batch)}))


def render_only(board, cam, home, reps: int) -> None:
    """Print the steady-state time of one render from slightly different poses (pose traced)."""
    run = jax.jit(lambda pose: C.render(board, cam, pose))
    poses = [home._replace(pos=home.pos + jnp.array([1e-4 * r, 0.0, 0.0])) for r in range(reps + 1)]
    t = time.perf_counter()
    compiled = run.lower(home).compile()
    compile_s = time.perf_counter() - t
    jax.block_until_ready(compiled(poses[0]))
    t = time.perf_counter()
    for pose in poses[1:]:
        out = compiled(pose)
    jax.block_until_ready(out)
    per_call = (time.perf_counter() - t) / reps
    print(json.dumps({
        "bench": "camera_render", "device": str(jax.devices()[0]), "jax": jax.__version__,
        "width": cam.width, "height": cam.height, "reps": reps, "compile_s": round(compile_s, 2),
        "s_per_render": round(per_call, 6), "renders_per_s": round(1 / per_call, 1)}))


if __name__ == "__main__":
    main()
