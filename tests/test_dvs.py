"""DVS model: event generation, noise, pooling, determinism and the socket event statistics."""
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from robot import dvs
from robot import camera as C
from robot import event_camera as E
from robot import socketboard as S

QUIET = ["dvs.shot_rate_hz=0.0", "dvs.leak_rate_hz=0.0"]
SMALL = ["camera.width=160", "camera.height=120", "camera.focal_px=160.0"]
MID = ["camera.width=320", "camera.height=240", "camera.focal_px=320.0"]


def _setup(overrides):
    cfg = C.load_rig(overrides=overrides)
    cam = C.make_camera(cfg.camera)
    return cfg, S.make_board(cfg.scene), cam, dvs.make_params(cfg.dvs, cam.height, cam.width), C.home_pose(cfg)


_frame_bin = jax.jit(partial(E.frame_bin, kernel="xla", unroll=False))
_render = jax.jit(C.render)


def _run(cfg, board, cam, params, home, key, bins=1, amp=None):
    """Counts f[bins, H, W] and spikes of `bins` tremor bins at the home pose."""
    k_tremor, k_init, k_bins = jax.random.split(key, 3)
    tremor = C.make_tremor(cfg.tremor, k_tremor)
    if amp is not None:
        tremor = tremor._replace(amp=jnp.float32(amp))
    t0 = C.tremor_poses(home, tremor, jnp.zeros(1))
    state = dvs.init(k_init, params, _render(board, cam, jax.tree.map(lambda a: a[0], t0)))
    counts, spikes = [], []
    for b in range(bins):
        poses = C.tremor_poses(home, tremor, C.bin_times(jnp.float32(b * 0.02), cfg.dvs.n_sub, 0.02))
        state, c, s = _frame_bin(board, cam, params, state, jax.random.fold_in(k_bins, b), poses)
        counts.append(np.asarray(c))
        spikes.append(np.asarray(s))
    return np.array(counts), np.array(spikes)


def test_pool_matrices_average_blocks_and_crop():
    cfg = C.load_rig()
    p = dvs.make_params(cfg.dvs, 480, 640)
    assert p.pool_rows.shape == (80, 480) and p.pool_cols.shape == (80, 640)
    assert np.allclose(p.pool_rows.sum(1), 1) and np.allclose(p.pool_cols.sum(1), 1)
    assert np.allclose(p.pool_cols[0, :8], 1 / 8) and np.allclose(p.pool_rows[0, :6], 1 / 6)
    crop = dvs.make_params(C.load_rig(overrides=["dvs.pool=crop"]).dvs, 480, 640)
    assert np.allclose(crop.pool_cols.sum(0)[:80], 0) and np.allclose(crop.pool_cols[0, 80:86], 1 / 6)


def test_contrast_step_gives_threshold_quantised_events():
    cfg = C.load_rig(overrides=QUIET + ["dvs.mismatch_sigma=0.0"])
    p = dvs.make_params(cfg.dvs, 6, 8)
    state = dvs.init(jax.random.PRNGKey(0), p, jnp.zeros((6, 8)))
    state = state._replace(ref=jnp.zeros((6, 8)))
    frames = jnp.concatenate([jnp.zeros((5, 6, 8)), jnp.full((5, 6, 8), 0.5)])
    state, counts, _ = dvs.step(p, state, jax.random.PRNGKey(1), frames)
    assert (np.asarray(counts) == 2).all()  # floor(0.5 / 0.2) ON events
    assert np.allclose(state.ref, 0.4)
    _, counts, _ = dvs.step(p, state, jax.random.PRNGKey(2), jnp.zeros((10, 6, 8)))
    assert (np.asarray(counts) == 2).all()  # back down: two OFF events


def test_refractory_period_caps_events_per_subsample():
    cfg = C.load_rig(overrides=QUIET + ["dvs.mismatch_sigma=0.0", "dvs.refractory_ms=1.0"])
    p = dvs.make_params(cfg.dvs, 2, 2)
    state = dvs.init(jax.random.PRNGKey(0), p, jnp.zeros((2, 2)))._replace(ref=jnp.zeros((2, 2)))
    _, counts, _ = dvs.step(p, state, jax.random.PRNGKey(1), jnp.full((1, 2, 2), 6.1))
    assert (np.asarray(counts) == 20).all()  # one 20 ms sub-sample: 30 events wanted, 20 ms / 1 ms allowed
    _, counts, _ = dvs.step(p, state, jax.random.PRNGKey(1), jnp.full((10, 2, 2), 3.1))
    assert (np.asarray(counts) == 15).all()  # 2 per 2 ms sub-sample until the reference catches up


def test_noise_rate_matches_shot_and_leak():
    cfg = C.load_rig(overrides=["dvs.shot_rate_hz=50.0", "dvs.leak_rate_hz=0.0"])
    p = dvs.make_params(cfg.dvs, 100, 100)
    state = dvs.init(jax.random.PRNGKey(0), p, jnp.zeros((100, 100)))
    _, counts, _ = dvs.step(p, state, jax.random.PRNGKey(1), jnp.zeros((10, 100, 100)))
    assert abs(counts.mean() - (1 - np.exp(-1.0))) < 0.02


def test_still_camera_gives_almost_only_noise_and_vibration_gives_edges():
    cfg, board, cam, params, home = _setup(SMALL)
    key = jax.random.PRNGKey(3)
    still, still_spikes = _run(cfg, board, cam, params, home, key, amp=0.0)
    vib, spikes = _run(cfg, board, cam, params, home, key)
    noise = cam.width * cam.height * cfg.dvs.shot_rate_hz * 0.02
    assert still.sum() < 3 * noise + 10
    assert vib.sum() > 100 * (still.sum() + 1)
    assert spikes.sum() > 30 and still_spikes.sum() <= 2  # rate-coded input spikes follow the events


def test_usb_makes_more_events_than_ethernet():
    cfg, board, cam, params, home = _setup(MID)
    counts, _ = _run(cfg, board, cam, params, home, jax.random.PRNGKey(0))
    boxes = C.socket_boxes(cfg, cam, home).round().astype(int)
    per = {n: counts[:, y0:y1, x0:x1].sum() for n, (x0, y0, x1, y1) in zip(S.SOCKETS, boxes)}
    assert per["usb"] > 1.5 * per["ethernet"]


def test_deterministic_given_key():
    cfg, board, cam, params, home = _setup(SMALL)
    a, sa = _run(cfg, board, cam, params, home, jax.random.PRNGKey(5), bins=2)
    b, sb = _run(cfg, board, cam, params, home, jax.random.PRNGKey(5), bins=2)
    c, _ = _run(cfg, board, cam, params, home, jax.random.PRNGKey(6), bins=2)
    assert (a == b).all() and (sa == sb).all() and not (a == c).all()


def test_looking_away_frame_is_empty_and_finite():
    cfg, board, cam, params, home = _setup(SMALL + QUIET)
    up = C.Pose(home.pos, jnp.eye(3))
    state = dvs.init(jax.random.PRNGKey(0), params, _render(board, cam, up))
    poses = C.Pose(jnp.broadcast_to(up.pos, (10, 3)), jnp.broadcast_to(up.rot, (10, 3, 3)))
    state, counts, spikes = _frame_bin(board, cam, params, state, jax.random.PRNGKey(1), poses)
    assert int(counts.sum()) == 0 and not bool(spikes.any())
    assert all(np.isfinite(np.asarray(x)).all() for x in state)


def test_frame_bin_matches_step_on_rendered_frames_and_vmaps():
    cfg, board, cam, params, home = _setup(SMALL)
    tremor = C.make_tremor(cfg.tremor, jax.random.PRNGKey(0))
    poses = C.tremor_poses(home, tremor, C.bin_times(jnp.float32(0), 10, 0.02))
    frames = jax.vmap(C.render, (None, None, 0))(board, cam, poses)
    state = dvs.init(jax.random.PRNGKey(1), params, frames[0])
    key = jax.random.PRNGKey(2)
    s1, c1, sp1 = _frame_bin(board, cam, params, state, key, poses)
    s2, c2, sp2 = jax.jit(dvs.step)(params, state, key, frames)
    assert (np.asarray(c1) == np.asarray(c2)).all() and (np.asarray(sp1) == np.asarray(sp2)).all()


def test_step_vmaps_over_trials():
    cfg = C.load_rig()
    p = dvs.make_params(cfg.dvs, 12, 16)
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    frames = jax.random.normal(jax.random.PRNGKey(1), (3, 4, 12, 16))
    states = jax.vmap(dvs.init, (0, None, 0))(keys, p, frames[:, 0])
    batched = jax.jit(jax.vmap(dvs.step, (None, 0, 0, 0)))(p, states, keys, frames)
    step = jax.jit(dvs.step)
    for i in range(3):
        one = step(p, jax.tree.map(lambda a: a[i], states), keys[i], frames[i])
        assert (np.asarray(batched[1][i]) == np.asarray(one[1])).all()
