"""Fused Pallas DVS-bin kernel (robot/camera_kernel.py), interpreted on CPU, against the XLA frame_bin."""
import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from robot import dvs
from robot import camera as C
from robot import camera_kernel as K
from robot import camera_tiles as T
from robot import event_camera as E
from robot import socketboard as S

SMALL = ["camera.width=96", "camera.height=64", "camera.focal_px=96"]
TILE = (16, 16)
_xla_bin = jax.jit(partial(E.frame_bin, kernel="xla"))
_kernel_bin = jax.jit(lambda *a: K.frame_bin(*a, interpret=True, tile=TILE))


def _rig(overrides=SMALL):
    cfg = C.load_rig(overrides=overrides)
    cam = C.make_camera(cfg.camera)
    return cfg, S.make_board(cfg.scene), cam, dvs.make_params(cfg.dvs, cam.height, cam.width)


def _tilted(pos, tilt_deg: float) -> C.Pose:
    """A pose at `pos` (metres) looking down, pitched by `tilt_deg` about the camera x axis (image top away)."""
    a = math.radians(tilt_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    return C.Pose(jnp.asarray(pos, jnp.float32), jnp.asarray(np.diag(C.MUJOCO_TO_CAMERA) @ rx, jnp.float32))


def _at(poses: C.Pose, i: int) -> C.Pose:
    """Sub-sample i of poses with an [n_sub] axis."""
    return C.Pose(poses.pos[i], poses.rot[i])


def _poses(cfg):
    """Home (tremor), moved and tilted near the board edge, and tilted past the horizon at the top."""
    return {"home": C.home_pose(cfg), "edge": _tilted([0.045, 0.03, 0.07], 25.0),
            "horizon": _tilted([0.0, -0.02, 0.05], 88.0)}


@pytest.fixture(scope="module")
def rig():
    return _rig()


def test_kernel_bins_match_xla_frame_bin(rig):
    cfg, board, cam, params = rig
    tremor = C.make_tremor(cfg.tremor, jax.random.PRNGKey(0))
    skipped = []
    for name, base in _poses(cfg).items():
        start = _at(C.tremor_poses(base, tremor, jnp.zeros(1)), 0)
        s_x = s_k = dvs.init(jax.random.PRNGKey(1), params, C.render(board, cam, start))
        ever = np.zeros((cam.height, cam.width), bool)
        for b in range(3):
            poses = C.tremor_poses(base, tremor, C.bin_times(jnp.float32(b * 0.02), cfg.dvs.n_sub, 0.02))
            key = jax.random.PRNGKey(10 + b)
            s_x, c_x, sp_x = _xla_bin(board, cam, params, s_x, key, poses)
            s_k, c_k, sp_k = _kernel_bin(board, cam, params, s_k, key, poses)
            assert c_k.dtype == jnp.int32 and sp_k.shape == sp_x.shape
            ever |= np.asarray(c_x != c_k)
            # a count can only differ where XLA and the kernel round a pixel to opposite sides of a threshold
            assert ever.mean() <= 1e-3, (name, b, int(ever.sum()))
            np.testing.assert_allclose(np.asarray(s_k.ref)[~ever], np.asarray(s_x.ref)[~ever], atol=1e-6)
            np.testing.assert_allclose(np.asarray(s_k.t_since)[~ever], np.asarray(s_x.t_since)[~ever], atol=1e-6)
            if not ever.any():
                np.testing.assert_array_equal(np.asarray(sp_k), np.asarray(sp_x))
            skipped += [K.uniform_tiles(board, cam, _at(poses, i), TILE)[0] for i in range(0, cfg.dvs.n_sub, 3)]
        assert int(np.asarray(c_x).sum()) > 0, name
    frac = float(np.mean([np.asarray(m).mean() for m in skipped]))
    assert 0.1 < frac < 0.95, frac


def _line(start, end, n: int, tilt_deg: float) -> C.Pose:
    """n poses evenly spaced from `start` to `end` (metres), pitched by `tilt_deg`: a moving camera."""
    path = [_tilted(np.asarray(start) + (np.asarray(end) - np.asarray(start)) * i / (n - 1), tilt_deg) for i in range(n)]
    return C.Pose(jnp.stack([p.pos for p in path]), jnp.stack([p.rot for p in path]))


@pytest.mark.parametrize("chunk", [T.CHUNK, 12])
def test_tiles_bins_equal_xla_frame_bin(rig, chunk):
    cfg, board, cam, params = rig
    tiles_bin = jax.jit(partial(T.frame_bin, tile=TILE, chunk=chunk))
    n_sub = cfg.dvs.n_sub
    moving = [_line([0.0, -0.01, 0.1], [0.02, 0.0, 0.09], 3 * n_sub + 1, 10.0),
              _line([0.045, 0.03, 0.07], [0.04, 0.02, 0.05], 3 * n_sub + 1, 60.0)]
    seen = set()
    for path in moving:
        s_x = s_t = dvs.init(jax.random.PRNGKey(1), params, C.render(board, cam, _at(path, 0)))
        for b in range(3):
            poses = jax.tree.map(lambda a: a[1 + b * n_sub:1 + (b + 1) * n_sub], path)
            key = jax.random.PRNGKey(20 + b)
            s_x, c_x, sp_x = _xla_bin(board, cam, params, s_x, key, poses)
            s_t, c_t, sp_t = tiles_bin(board, cam, params, s_t, key, poses)
            for x, t in zip((*s_x, c_x, sp_x), (*s_t, c_t, sp_t)):
                np.testing.assert_array_equal(np.asarray(t), np.asarray(x))
            masks = np.asarray(T.uniform_masks(board, cam, poses, TILE))
            seen |= {"skip" if masks.any() else "", "render" if not masks.all() else "",
                     "passes" if (~masks).sum(1).max() > masks.shape[1] // chunk else ""}
        assert int(np.asarray(c_x).sum()) > 0
    assert {"skip", "render", "passes" if chunk > T.CHUNK else "skip"} <= seen


def test_tiles_render_equals_render_with_glare_and_at_home():
    cfg, board, cam, _ = _rig(SMALL + ["scene.glare=[{x_mm = 5.0, y_mm = 5.0}]"])
    assert not np.asarray(K.uniform_tiles(board, cam, C.home_pose(cfg), TILE)[0]).any()
    cfg, board, cam, _ = _rig()
    pose = C.home_pose(cfg)
    mask = T.uniform_masks(board, cam, jax.tree.map(lambda a: a[None], pose), TILE)[0]
    tiles = jax.jit(lambda p, m: T.render_tiles(board, cam, p, m, TILE))  # board compiled in, as in the runs
    img, ref = tiles(pose, mask), jax.jit(lambda p: C.render(board, cam, p))(pose)
    np.testing.assert_array_equal(np.asarray(img), np.asarray(ref))
    assert bool(mask.any()) and not bool(mask.all())


def test_uniform_tiles_are_exact_and_cover_all_cases(rig):
    cfg, board, cam, _ = rig
    th, tw = TILE
    seen = set()
    for name, pose in _poses(cfg).items():
        mask, value = map(np.asarray, K.uniform_tiles(board, cam, pose, TILE))
        assert mask.shape == (cam.height // th, cam.width // tw)
        pixels, xla = np.asarray(K.render_pixels(board, cam, pose)), np.asarray(C.render(board, cam, pose))
        np.testing.assert_allclose(pixels, xla, atol=1e-6)
        for i, j in zip(*np.nonzero(mask)):
            tile = pixels[i * th:(i + 1) * th, j * tw:(j + 1) * tw]
            assert (tile == value[i, j]).all(), (name, i, j)  # bit for bit, the same arithmetic
        background = math.log(cfg.camera.background + C.EPS_I)
        seen |= {"skip" if mask.any() else "", "render" if not mask.all() else "",
                 "miss" if np.isclose(value[mask], background).any() else ""}
    assert {"skip", "render", "miss"} <= seen


def test_full_rig_home_skips_most_tiles_exactly():
    cfg, board, cam, _ = _rig(())
    pose = C.home_pose(cfg)
    assert K.tile_shape(cam) == (32, 32)
    mask, value = map(np.asarray, K.uniform_tiles(board, cam, pose))
    assert 0.7 < mask.mean() < 0.9  # the sockets' tiles render, the plain board around them does not
    img = np.asarray(K.render_pixels(board, cam, pose))
    tiles = img.reshape(15, 32, 20, 32).transpose(0, 2, 1, 3)
    assert (tiles[mask] == value[mask][:, None, None]).all()


def test_glare_turns_skip_off_and_odd_sizes_pad():
    cfg, board, cam, _ = _rig(SMALL + ["scene.glare=[{x_mm = 5.0, y_mm = 5.0}]"])
    assert not np.asarray(K.uniform_tiles(board, cam, C.home_pose(cfg), TILE)[0]).any()
    assert K.tile_shape(C.make_camera(C.load_rig(overrides=["camera.height=44"]).camera)) == (8, 32)


def test_kernel_is_a_config_value_resolved_before_tracing(monkeypatch):
    monkeypatch.setenv("NEUROJAX_CAMERA_KERNEL", "pallas")  # the environment plays no part
    assert E.resolve_kernel("auto", "cpu") == "tiles"
    assert E.resolve_kernel("auto", "gpu") == "pallas"
    assert E.resolve_kernel("pallas", "cpu") == "pallas-interpret"
    assert E.resolve_kernel("xla", "gpu") == "xla"
    with pytest.raises(ValueError, match="camera.kernel"):
        E.resolve_kernel("cuda", "gpu")
    with pytest.raises(ValueError, match="camera.kernel"):
        C.load_rig(overrides=['camera.kernel="cuda"'])
