"""Robot model, controller and physics env: geometry from the scene, home pose, actor directions, contact, MJX."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from robot import arm as A
from robot import controller as ctl
from robot import camera as C
from robot import mjcf as iiwa
from robot import socketboard as S


@pytest.fixture(scope="module")
def arm():
    return A.make_arm(A.load_config())


def _run(arm, counts, n, seed=0, vib=True):
    s = A.reset(arm, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    obs = []
    for _ in range(n):
        if vib:
            s, o = A.step(arm, s, counts, rng)
        else:
            s, o = A.step_native(arm, s, np.asarray(counts), np.zeros((arm.spec.n_substeps, 3)))
        obs.append(o)
    return s, obs


def test_fk_zero_pose_matches_published_lengths(arm):
    k = A.forward_kinematics(arm, np.zeros(7))
    base = np.array(A.load_config().arm.base_pos)
    np.testing.assert_allclose(k.flange_pos - base, [0, 0, 0.36 + 0.42 + 0.40 + 0.126], atol=1e-9)


def test_home_pose_camera_over_board_peg_down(arm):
    rig = C.load_rig()
    cam, board = iiwa.arm_camera(rig), iiwa.arm_board(rig.scene)
    k = A.forward_kinematics(arm, arm.home_q)
    h = cam.home_height
    np.testing.assert_allclose(k.cam_pos, [*board.centre, h], atol=1e-4)
    np.testing.assert_allclose(k.cam_mat, np.diag(C.MUJOCO_TO_CAMERA), atol=1e-4)  # image right=+x, down=-y
    s, o = A.step_native(arm, A.reset(arm, np.random.default_rng(0)), np.zeros(5, int), np.zeros((10, 3)))
    np.testing.assert_allclose(o.cam_mat[0], np.diag([1.0, -1.0, -1.0]), atol=5e-2)  # robot.camera Pose.rot
    np.testing.assert_allclose(k.tip_mat[:, 2], [0, 0, -1], atol=1e-4)  # peg points down
    assert k.tip_pos[2] > 0.02                                           # above the board
    hx, hy = iiwa.view_half_extent(h, cam)
    assert hx <= board.size[0] / 2 + 1e-9 and hy <= board.size[1] / 2 + 1e-9  # board fills view
    assert abs(arm.home_q[iiwa.LOCKED_JOINT]) < 1e-12


def test_home_pose_peg_aim_puts_peg_above_board_centre():
    arm = A.make_arm(A.load_config(overrides=['home.aim="peg"']))
    k = A.forward_kinematics(arm, arm.home_q)
    np.testing.assert_allclose(k.tip_pos[:2], [0.0, 0.0], atol=1e-4)
    np.testing.assert_allclose(k.tip_mat[:, 2], [0, 0, -1], atol=1e-4)


def test_camera_offset_is_minimal_and_checked():
    cfg = A.load_config()
    cam = iiwa.arm_camera(C.load_rig())
    dmin = iiwa.min_camera_offset(cfg.tool, cam)
    tv = math.tan(math.radians(iiwa.vfov_deg(cam)) / 2)
    depth = iiwa.tip_depth(cfg.tool) - cfg.tool.lens_depth
    assert dmin == pytest.approx(cfg.tool.plug_size[0] / 2 + depth * tv)  # plug tip on the frustum edge
    with pytest.raises(ValueError, match="peg into the view"):
        A.make_arm(A.load_config(overrides=[f"tool.camera_offset={dmin * 0.9}"]))


@pytest.mark.parametrize("bad", ["arm.link_masses=[1.0, 2.0]", "controller.window=0", "backend=\"gpu\"",
                                 "board.nope=1", "physics.timestep=-1.0"])
def test_bad_config_raises(bad):
    with pytest.raises(ValueError):
        A.make_arm(A.load_config(overrides=[bad]))


@pytest.mark.parametrize("i, axis, sign", [(0, 2, -1), (1, 1, -1), (2, 1, +1), (3, 0, +1), (4, 0, -1)])
def test_each_actor_neuron_moves_tip_the_commanded_way(arm, i, axis, sign):
    counts = np.zeros(5, int)
    counts[i] = 1
    s0 = A.reset(arm, np.random.default_rng(0))
    s, obs = _run(arm, counts, 25)       # 0.5 s
    dx = obs[-1].tip_pos - s0.x_des
    cfg = arm.spec.ctrl
    expect = (cfg.speed_z if axis == 2 else cfg.speed_xy) * (0.5 - 0.02 * (cfg.window - 1) / 2)
    assert sign * dx[axis] > 0.6 * expect
    others = [a for a in range(3) if a != axis]
    assert np.abs(dx[others]).max() < 0.25 * expect
    assert abs(s.qpos[iiwa.LOCKED_JOINT] - arm.spec.q_locked) < 1e-3   # joint 3 stays fixed
    assert not s.bad


def test_velocity_command_and_window():
    cfg = ctl.ControllerConfig()
    buf = np.zeros((cfg.window, 5), np.int32)
    buf = ctl.push_counts(buf, np.array([1, 1, 0, 1, 0]))
    v = ctl.velocity_command(cfg, buf)
    np.testing.assert_allclose(v, [cfg.speed_xy / cfg.window, -cfg.speed_xy / cfg.window, -cfg.speed_z / cfg.window])


def test_vibration_moves_camera_a_fraction_of_a_mm_without_drift(arm):
    s, obs = _run(arm, np.zeros(5, int), 60)
    cam = np.concatenate([o.cam_pos for o in obs[10:]])
    std = cam[:, :2].std(axis=0)
    assert np.all(std > 0.05e-3) and np.all(std < 0.4e-3), std
    drift = np.linalg.norm(obs[-1].tip_pos[:2] - obs[10].tip_pos[:2])
    assert drift < 1e-3
    assert not any(o.contact for o in obs)


def test_descent_makes_contact(arm):
    s, obs = _run(arm, np.array([1, 0, 0, 0, 0]), 700, vib=False)   # 5.5 cm at 5 mm/s
    hit = [k for k, o in enumerate(obs) if o.contact]
    assert hit, "no contact while descending onto the board"
    o = obs[hit[0]]
    assert abs(o.tip_pos[2]) < 3e-3 and s.contact and not s.bad
    assert int(o.socket) == ctl.socket_under(arm.socket_rects, o.tip_pos[:2], np.array(arm.spec.plug_half_xy),
                                             arm.spec.rim)


def test_socket_under_and_image_convention(arm):
    rects = arm.socket_rects
    half = np.array(arm.spec.plug_half_xy)
    for k, name in enumerate(iiwa.SOCKETS):
        assert ctl.socket_under(rects, rects[k, :2], half, 0.002) == k
    assert ctl.socket_under(rects, np.array([0.0, 0.0]), half, 0.002) == -1
    usb, eth, hdmi, dp = rects[:, :2]
    assert usb[0] > 0 > usb[1] and eth[0] < 0 and eth[1] < 0 and hdmi[0] < 0 < hdmi[1] and dp[0] > 0 and dp[1] > 0


def test_nan_is_flagged_bad_not_raised(arm, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # MuJoCo writes MUJOCO_LOG.TXT on the blow-up warning
    s = A.reset(arm, np.random.default_rng(0))
    s = dataclasses.replace(s, qvel=np.full(7, np.nan))
    s, o = A.step(arm, s, np.zeros(5, int), np.random.default_rng(0))
    assert s.bad and o.bad and np.isnan(o.tip_pos).all()
    s, o = A.step(arm, s, np.zeros(5, int), np.random.default_rng(0))   # stays bad, frozen
    assert s.bad and o.bad
    s = dataclasses.replace(A.reset(arm, np.random.default_rng(0)), qvel=np.full(7, 1e9))  # blow-up
    s, o = A.step(arm, s, np.zeros(5, int), np.random.default_rng(0))
    assert s.bad


def test_scene_moves_the_rendered_board_the_collision_board_and_the_success_zone_together():
    """One owner of the geometry: moving a socket in the scene moves its rim, its success rectangle and
    its render, and the arm's camera field of view is the scene camera's."""
    rig = C.load_rig()
    moved = dataclasses.replace(rig, scene=dataclasses.replace(rig.scene, sockets=tuple(
        dataclasses.replace(s, x_mm=s.x_mm + 5.0) if s.kind == "usb" else s for s in rig.scene.sockets)))
    a0, a1 = A.make_arm(A.load_config(), rig), A.make_arm(A.load_config(), moved)
    usb = S.SOCKETS.index("usb")
    np.testing.assert_allclose(np.asarray(a1.socket_rects)[usb, 0] - np.asarray(a0.socket_rects)[usb, 0], 0.005)
    assert 'name="rim_usb_0"' in a1.xml and a1.xml != a0.xml
    np.testing.assert_allclose(S.socket_centres(moved.scene)[usb], np.asarray(a1.socket_rects)[usb, :2])
    assert tuple(np.asarray(a0.socket_rects)[usb, 2:] * 1e3) == pytest.approx(S.socket_opening_mm("usb"))
    cam = iiwa.arm_camera(rig)
    assert math.tan(math.radians(cam.hfov_deg) / 2) == pytest.approx(rig.camera.width / 2 / rig.camera.focal_px)
    with pytest.raises(ValueError, match="yaw_deg"):
        iiwa.arm_board(dataclasses.replace(rig.scene, board=dataclasses.replace(rig.scene.board, yaw_deg=5.0)))


def test_mjx_model_matches_the_native_model_at_home():
    """The MJX model is the native one: same sizes, and forward kinematics puts the plug tip at the same place."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx
    arm = A.make_arm(A.load_config(overrides=['backend="mjx"']))
    m = arm.mj_model
    assert (arm.mjx_model.nq, arm.mjx_model.nv, arm.mjx_model.ngeom) == (m.nq, m.nv, m.ngeom)
    d = mjx.make_data(arm.mjx_model).replace(qpos=jnp.asarray(arm.home_q, jnp.float32))
    d = jax.jit(mjx.kinematics)(arm.mjx_model, d)
    tip = A.forward_kinematics(arm, arm.home_q)
    np.testing.assert_allclose(np.asarray(d.site_xpos[arm.spec.tip_site]), tip.tip_pos, atol=1e-5)


def test_mjx_reset_under_vmap_puts_the_tip_target_at_each_trials_tip():
    """Vmapped with the arm an argument of the program (as `neurojax trials` runs it), `reset` gives each
    trial its own noisy pose and a tip target at that pose's tip (native kinematics of the same angles)."""
    import jax
    arm = A.make_arm(A.load_config(overrides=['backend="mjx"']))
    keys = jax.random.split(jax.random.PRNGKey(3), 3)
    s = jax.jit(lambda a, k: jax.vmap(lambda k: A.reset(a, k))(k))(arm, keys)
    q = np.asarray(s.qpos)
    assert q.shape == (3, arm.spec.nq) and not np.allclose(q[0], q[1])
    for qi, x in zip(q, np.asarray(s.x_des)):
        np.testing.assert_allclose(x, A.forward_kinematics(arm, qi.astype(float)).tip_pos, atol=1e-5)


@pytest.mark.slow
def test_mjx_matches_native_one_step():
    """One control step from the same state, same forces (free space; compile ~40-100 s on 2 CPUs)."""
    import jax
    import jax.numpy as jnp
    ov = ["physics.contacts=false", "physics.n_substeps=2"]
    armn = A.make_arm(A.load_config(overrides=ov))
    armx = A.make_arm(A.load_config(overrides=ov + ['backend="mjx"']))
    s = A.reset(armn, np.random.default_rng(0))
    c = np.array([1, 0, 0, 1, 0])
    f = np.zeros((2, 3))
    f[:, :2] = 1.0
    sn, on = A.step_native(armn, s, c, f)
    sx, ox = jax.jit(A.step_mjx)(armx, jax.tree.map(jnp.asarray, s), jnp.asarray(c), jnp.asarray(f))
    np.testing.assert_allclose(np.asarray(sx.qpos), sn.qpos, atol=1e-5)
    np.testing.assert_allclose(np.asarray(sx.qvel), sn.qvel, atol=1e-3)
    np.testing.assert_allclose(np.asarray(ox.cam_pos), on.cam_pos, atol=1e-5)
    np.testing.assert_allclose(np.asarray(ox.cam_mat), on.cam_mat, atol=1e-5)
    assert not bool(ox.bad)
    bad = dataclasses.replace(jax.tree.map(jnp.asarray, s), qvel=jnp.full(7, jnp.nan))
    sb, ob = jax.jit(A.step_mjx)(armx, bad, jnp.asarray(c), jnp.asarray(f))
    assert bool(sb.bad) and bool(ob.bad)
