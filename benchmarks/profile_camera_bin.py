"""The camera bin's parts timed alone at real shapes (640x480, home pose, batch 1), microseconds, best of 3.

Usage: PYTHONPATH=$PWD taskset -c 1 python benchmarks/profile_camera_bin.py
render_full: one `camera.render`; tile_test: the uniform-tile test of one sub-sample; render_tiles:
one sub-sample by `camera_tiles.render_tiles`; substep: one `dvs._substep`; dvs_10_rolled: a bin's
ten sub-steps on given frames (rolled scan); finish: shot noise + pooling + rate code; encode: pooling
+ rate code alone; bin_xla / bin_tiles: the whole bin per kernel; uniform_frac: tiles skipped.
"""
import time, json, jax, jax.numpy as jnp
from robot import dvs, camera as C, socketboard as S, camera_tiles as T, event_camera as E
def timeit(f, args, reps=20):
    jax.block_until_ready(f(*args)); best=1e9
    for _ in range(3):
        t=time.perf_counter()
        for _ in range(reps): out=f(*args)
        jax.block_until_ready(out); best=min(best,(time.perf_counter()-t)/reps)
    return round(best*1e6)
cfg = C.load_rig(); board, cam = S.make_board(cfg.scene), C.make_camera(cfg.camera)
params = dvs.make_params(cfg.dvs, cam.height, cam.width)
home = C.home_pose(cfg); tile = T.tile_shape(cam)
tremor = C.make_tremor(cfg.tremor, jax.random.PRNGKey(0))
poses = C.tremor_poses(home, tremor, C.bin_times(jnp.float32(0), cfg.dvs.n_sub, 0.02))
p0 = jax.tree.map(lambda a: a[0], poses)
img = jax.jit(lambda p: C.render(board, cam, p))(p0)
state = dvs.init(jax.random.PRNGKey(1), params, img); key = jax.random.PRNGKey(2)
m = T.uniform_masks(board, cam, jax.tree.map(lambda a: a[None], p0), tile)[0]
dt = params.bin_s / cfg.dvs.n_sub
frames = jax.jit(jax.vmap(lambda p: C.render(board, cam, p)))(poses)
def dvs_rolled(s, fr):
    def body(c, f):
        s, n = dvs._substep(params.refractory_s, params.leak_rate_hz, c[0], f, dt); return (s, c[1] + n), None
    return jax.lax.scan(body, (s, jnp.zeros(s.ref.shape, jnp.int32)), fr)[0]
r = {"render_full": timeit(jax.jit(lambda p: C.render(board, cam, p)), (p0,)),
     "tile_test": timeit(jax.jit(lambda p: T.uniform_masks(board, cam, jax.tree.map(lambda a: a[None], p), tile)), (p0,)),
     "render_tiles": timeit(jax.jit(lambda p, m: T.render_tiles(board, cam, p, m, tile)), (p0, m)),
     "substep": timeit(jax.jit(lambda s, li: dvs._substep(params.refractory_s, params.leak_rate_hz, s, li, dt)), (state, img)),
     "dvs_10_rolled": timeit(jax.jit(dvs_rolled), (state, frames), 10),
     "finish": timeit(jax.jit(lambda k, c: dvs._finish(params, k, c)), (key, jnp.ones(img.shape, jnp.int32))),
     "encode": timeit(jax.jit(lambda k, c: dvs.encode(params, k, c)), (key, jnp.ones(img.shape, jnp.int32))),
     "bin_xla": timeit(jax.jit(lambda s, k, p: E.frame_bin(board, cam, params, s, k, p, kernel="xla")), (state, key, poses), 10),
     "bin_tiles": timeit(jax.jit(lambda s, k, p: E.frame_bin(board, cam, params, s, k, p, kernel="tiles")), (state, key, poses), 10),
     "uniform_frac": round(float(m.mean()), 3)}
print(json.dumps(r))
