"""Socketboard scene and camera geometry: layout, quadrants, image motion, looking away."""
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.config import ConfigError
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
