"""Socketboard scene and camera geometry: layout, quadrants, image motion, looking away."""
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.engine.config import ConfigError
from robot import camera as C
from robot import socketboard as S

SMALL = ["camera.width=160", "camera.height=120", "camera.focal_px=160.0"]


@pytest.fixture(scope="module")
def rig():
    cfg = C.load_rig(overrides=SMALL)
    return cfg, S.make_board(cfg.scene), C.make_camera(cfg.camera), C.home_pose(cfg)


@pytest.fixture(scope="module")
def render():
    return jax.jit(C.render)


def test_default_config_loads_with_paper_layout():
    cfg = C.load_rig()
    assert S.SOCKETS == ("usb", "ethernet", "hdmi", "displayport")
    assert (cfg.camera.width, cfg.camera.height) == (640, 480)
    assert cfg.scene.target == "usb"
    assert S.make_board(cfg.scene).normals.shape[1:] == (S.K_MAX, 2)


def test_bad_config_values_raise():
    with pytest.raises(ConfigError, match="allowed"):
        C.load_rig(overrides=["scene.target=vga"])
    with pytest.raises(ConfigError, match="unknown key"):
        C.load_rig(overrides=["camera.zoom=2"])
    cfg = C.load_rig()
    twice = dataclasses.replace(cfg.scene, sockets=cfg.scene.sockets[:3] + cfg.scene.sockets[:1])
    with pytest.raises(ValueError, match="exactly once"):
        S.make_board(twice)


def test_each_socket_in_its_quadrant_of_the_80x80_field(rig):
    cfg, _, cam, home = rig
    centres = jnp.asarray(np.concatenate([S.socket_centres(cfg.scene), np.zeros((4, 1))], 1), jnp.float32)
    uv = np.asarray(C.project(cam, home, centres))
    field = uv * np.array([80 / cam.width, 80 / cam.height])
    right, bottom = field[:, 0] > 40, field[:, 1] > 40
    assert dict(zip(S.SOCKETS, zip(right, bottom))) == {
        "usb": (True, True), "ethernet": (False, True), "hdmi": (False, False), "displayport": (True, False)}
    boxes = C.socket_boxes(cfg, cam, home)
    assert (boxes[:, :2] >= 0).all() and (boxes[:, 2] <= cam.width).all() and (boxes[:, 3] <= cam.height).all()


def test_board_fills_view_and_sockets_are_dark_holes(rig, render):
    cfg, board, cam, home = rig
    inten = np.exp(np.asarray(render(board, cam, home)))
    assert np.isclose(np.median(inten), cfg.scene.board.reflectance, atol=0.01)
    assert inten.max() > 0.8 and inten.min() < 0.1  # white paint / metal and dark cavities
    uv = np.asarray(C.project(cam, home, jnp.array([[-0.025, -0.02, 0.0]])))[0]
    assert inten[int(uv[1]), int(uv[0])] < 0.15  # the ethernet cavity centre is dark


def _shift(a, b, max_shift=8):
    """Integer (dx, dy) that best maps image a onto image b."""
    best, arg = np.inf, None
    m = max_shift
    for dy in range(-m, m + 1):
        for dx in range(-m, m + 1):
            err = np.mean((np.roll(a, (dy, dx), (0, 1))[m:-m, m:-m] - b[m:-m, m:-m]) ** 2)
            if err < best:
                best, arg = err, (dx, dy)
    return arg


def test_image_moves_opposite_to_camera_translation(rig, render):
    _, board, cam, home = rig
    base = np.asarray(render(board, cam, home))
    step_m = 0.003  # 3 mm at 100 mm height and f=160 px: 4.8 px
    moved_x = np.asarray(render(board, cam, home._replace(pos=home.pos + jnp.array([step_m, 0, 0]))))
    moved_y = np.asarray(render(board, cam, home._replace(pos=home.pos + jnp.array([0, step_m, 0]))))
    assert _shift(base, moved_x) == (-5, 0)  # camera to world +x: scene slides left
    assert _shift(base, moved_y) == (0, 5)   # camera to world +y (image up): scene slides down
    usb = jnp.array([[0.025, -0.01875, 0.0]])
    far = np.asarray(C.project(cam, home, usb))[0] - [cam.cx, cam.cy]
    near = np.asarray(C.project(cam, home._replace(pos=home.pos * jnp.array([1, 1, 0.5])), usb))[0]
    assert np.allclose(near - [cam.cx, cam.cy], 2 * far, atol=1e-3)  # half the height, twice the offset


def test_looking_away_gives_finite_background(rig, render):
    _, board, cam, home = rig
    up = C.Pose(home.pos, jnp.diag(jnp.array([1.0, 1.0, 1.0])))
    side = C.Pose(home.pos, jnp.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]).T)
    below = C.Pose(home.pos * jnp.array([1, 1, -1]), home.rot)
    for pose in (up, below):
        img = np.asarray(render(board, cam, pose))
        assert np.isfinite(img).all() and np.ptp(img) == 0
    assert np.isfinite(np.asarray(render(board, cam, side))).all()


def test_glare_and_occluder_brighten_and_cover(rig):
    cfg, _, _, home = rig
    scene = dataclasses.replace(cfg.scene, glare=(S.GlareConfig(0.0, 0.0, 5.0, 2.0),))
    occ = dataclasses.replace(cfg.camera, occluders=(C.OccluderConfig(0.0, 0.0, 0.25, 0.25, 0.05),))
    base = np.asarray(C.render(S.make_board(cfg.scene), C.make_camera(cfg.camera), home))
    glare = np.asarray(C.render(S.make_board(scene), C.make_camera(cfg.camera), home))
    hidden = np.asarray(C.render(S.make_board(cfg.scene), C.make_camera(occ), home))
    assert glare[60, 80] > base[60, 80] + 1.0 and np.allclose(glare[0, 0], base[0, 0], atol=1e-3)
    assert np.allclose(hidden[:29, :39], np.log(0.05 + 1e-3)) and np.allclose(hidden[60:], base[60:])


def _render_reference(board, cam, pose):
    """The plain renderer (no occluders): every primitive of `board.normals/offsets/refl` at every pixel, in order."""
    u = (jnp.arange(cam.width, dtype=jnp.float32) + 0.5 - cam.cx) / cam.fx
    v = (jnp.arange(cam.height, dtype=jnp.float32) + 0.5 - cam.cy) / cam.fy
    d = pose.rot[:, 0] * u[None, :, None] + pose.rot[:, 1] * v[:, None, None] + pose.rot[:, 2]
    dz, pz = d[..., 2], pose.pos[2]
    hit = (dz < -1e-6) & (pz > 0)
    t = jnp.where(hit, pz / jnp.where(hit, -dz, 1.0), 0.0)
    x, y = pose.pos[0] + t * d[..., 0], pose.pos[1] + t * d[..., 1]
    norm2 = jnp.sum(d * d, axis=-1)
    inv_fp = cam.fx * jnp.maximum(-dz, 0.1 * jnp.sqrt(norm2)) / jnp.maximum(t * norm2, 1e-9)
    shade = jnp.broadcast_to(board.table, x.shape)
    n, o = board.normals, board.offsets
    for p in range(n.shape[0]):
        sd = x * n[p, 0, 0] + y * n[p, 0, 1] - o[p, 0]
        for k in range(1, n.shape[1]):
            sd = jnp.maximum(sd, x * n[p, k, 0] + y * n[p, k, 1] - o[p, k])
        shade = shade + jnp.clip(0.5 - sd * inv_fp, 0.0, 1.0) * (board.refl[p] - shade)
    for g in range(board.glare_amp.shape[0]):
        r2 = (x - board.glare_xy[g, 0]) ** 2 + (y - board.glare_xy[g, 1]) ** 2
        shade = shade + board.glare_amp[g] * jnp.exp(-0.5 * r2 / board.glare_sigma[g] ** 2)
    return jnp.log(jnp.where(hit, board.illum * shade, cam.background) + C.EPS_I)


def _turned(pose, tilt_deg=0.0, yaw_deg=0.0, roll_deg=0.0, shift_mm=(0.0, 0.0, 0.0)):
    """`pose` turned about the world x (tilt), y (roll) and z (yaw) axes at its centre, then shifted."""
    a, b, c = np.radians([tilt_deg, roll_deg, yaw_deg])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    rot = jnp.asarray(rz @ ry @ rx, jnp.float32) @ pose.rot
    return C.Pose(pose.pos + jnp.asarray(shift_mm, jnp.float32) * 1e-3, rot)


def _test_poses(home):
    """Home, jittered, tilted, yawed, low (40 mm) and looking-away poses."""
    rs = np.random.default_rng(0)
    jitter = [_turned(home, *rs.normal(0, 3, 3), shift_mm=rs.normal(0, 3, 3)) for _ in range(3)]
    low = C.Pose(home.pos * jnp.array([1, 1, 0.4]), home.rot)
    side = C.Pose(home.pos, jnp.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]).T)
    return [home, *jitter, _turned(home, tilt_deg=25), _turned(home, yaw_deg=40, roll_deg=-20),
            _turned(low, tilt_deg=20, yaw_deg=-60, shift_mm=(20, -15, 0)), low, side]


def _assert_same_as_reference(board, cam, poses):
    new, ref = jax.jit(C.render), jax.jit(_render_reference)
    for i, pose in enumerate(poses):
        a, b = np.asarray(new(board, cam, pose)), np.asarray(ref(board, cam, pose))
        assert np.isfinite(a).all(), i
        assert np.abs(a - b).max() <= 1e-5, (i, np.abs(a - b).max())


@pytest.mark.parametrize("scene_set", [
    [], ["scene.board.yaw_deg=30.0", "scene.board.x_mm=7.0"], ["scene.board.outline_mm=0.0"],
    ["scene.glare=[{x_mm = 20.0, y_mm = -10.0, sigma_mm = 8.0, amplitude = 1.5}]"]])
def test_grouped_render_equals_all_primitives(scene_set):
    cfg = C.load_rig(overrides=SMALL + scene_set)
    board, cam = S.make_board(cfg.scene), C.make_camera(cfg.camera)
    assert board.centres.shape[0] == 4  # one group per socket
    _assert_same_as_reference(board, cam, _test_poses(C.home_pose(cfg)))


def test_grouped_render_equals_all_primitives_rotated_sockets_full_size():
    cfg = C.load_rig()
    turns = {"usb": 90.0, "ethernet": -30.0, "hdmi": 45.0, "displayport": 180.0}
    sockets = tuple(dataclasses.replace(s, rotation_deg=turns[s.kind]) for s in cfg.scene.sockets[::-1])
    board = S.make_board(dataclasses.replace(cfg.scene, sockets=sockets))
    assert board.centres.shape[0] == 4
    _assert_same_as_reference(board, C.make_camera(cfg.camera), _test_poses(C.home_pose(cfg)))


def test_close_sockets_fall_back_to_one_group():
    cfg = C.load_rig(overrides=SMALL)
    near = {"usb": (5.0, -5.0), "ethernet": (-5.0, -5.0), "hdmi": (-6.0, 5.0), "displayport": (6.0, 5.0)}  # overlap
    sockets = tuple(dataclasses.replace(s, x_mm=near[s.kind][0], y_mm=near[s.kind][1]) for s in cfg.scene.sockets)
    board = S.make_board(dataclasses.replace(cfg.scene, sockets=sockets))
    assert board.centres.shape[0] == 1 and len(board.sockets.refl) == board.refl.shape[0] - 1  # all, in order
    _assert_same_as_reference(board, C.make_camera(cfg.camera), _test_poses(C.home_pose(cfg))[:3])


def test_render_vmaps_over_boards(rig):
    cfg, board, cam, home = rig
    scene = dataclasses.replace(cfg.scene, board=dataclasses.replace(cfg.scene.board, yaw_deg=15.0))
    other = S.make_board(scene)
    both = jax.tree.map(lambda a, b: jnp.stack([a, b]), board, other)
    imgs = np.asarray(jax.vmap(C.render, (0, None, None))(both, cam, home))
    assert np.allclose(imgs[1], np.asarray(C.render(other, cam, home)), atol=1e-6)
    assert np.abs(imgs[0] - imgs[1]).max() > 0.1
