"""Socket holes (collision) and the classical insertion search: geometry, stability, insert / no insert, force limit."""
from __future__ import annotations

import numpy as np
import pytest

from robot import arm as A
from robot import insertion_phase as I
from robot import insertion as ins
from robot.socketboard import SOCKETS

ETH = SOCKETS.index("ethernet")
SEED = 424242  # development seed (< 1,000,000) of the reset noise and the search points


@pytest.fixture(scope="module")
def arm():
    return A.make_arm(A.load_config(overrides=["insertion.enabled=true"]))


def _still(k):
    return np.zeros((10, 3))


def _hold(arm, xy, z, steps):
    """Drive the tip target to (xy, z) at up to 5 cm/s from a reset and hold it; returns the tips, pushes, bad flags."""
    s = A.reset(arm, np.random.default_rng(SEED))
    tips, push, bad = [], [], []
    goal = np.array([*xy, z])
    for _ in range(steps):
        v = np.clip((goal - s.x_des) / arm.spec.control_dt, -0.05, 0.05)
        s, o = A.step_native_velocity(arm, s, v, _still(0))
        tips.append(o.tip_pos)
        push.append(float(o.push_max))
        bad.append(bool(o.bad))
    return np.array(tips), np.array(push), np.array(bad)


def test_disabled_model_has_the_board_plane_and_no_holes():
    arm = A.make_arm(A.load_config())
    assert 'name="board_plane"' in arm.xml and "top_0" not in arm.xml and arm.spec.holes == ()


def test_holes_are_the_openings_plus_clearance_and_the_top_tiles_the_rest(arm):
    c = arm.spec.insertion
    holes = np.array(arm.spec.holes)
    np.testing.assert_allclose(holes[:, :2], np.asarray(arm.socket_rects)[:, :2])
    np.testing.assert_allclose(holes[:, 2:], np.asarray(arm.socket_rects)[:, 2:] + 2 * c.clearance)
    boxes = np.array(ins.slab_boxes(holes, (0.0, 0.0), c.table_half))
    area = ((boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2])).sum()
    assert area == pytest.approx((2 * c.table_half) ** 2 - (holes[:, 2] * holes[:, 3]).sum(), rel=1e-12)
    centre = (boxes[:, [0, 2]] + boxes[:, [1, 3]]) / 2
    for h in holes:  # no box covers a hole's centre
        assert not ((np.abs(centre - h[:2]) < (boxes[:, [1, 3]] - boxes[:, [0, 2]]) / 2).all(axis=1)).any()
    plug = A.make_arm(A.load_config(overrides=["insertion.enabled=true", 'insertion.opening="plug"']))
    np.testing.assert_allclose(np.array(plug.spec.holes)[:, 2:], [[0.0138 + 0.004, 0.0117 + 0.004]] * 4)
    with pytest.raises(ValueError, match="clearance"):
        A.make_arm(A.load_config(overrides=["insertion.enabled=true", "insertion.clearance=0.015"]))


def test_aligned_plug_drops_to_the_hole_floor_and_flat_board_holds_it(arm):
    hole = np.array(arm.spec.holes[ETH])
    depth = arm.spec.insertion.depth
    tips, push, bad = _hold(arm, hole[:2], -depth, 300)           # push the target to the floor depth
    assert not bad.any() and np.isfinite(tips).all()
    assert tips[-1, 2] == pytest.approx(-depth, abs=5e-4)          # reaches the hole's bottom
    below = tips[:, 2] < 0                                         # wherever it is below the surface: inside
    assert (np.abs(tips[below, :2] - hole[:2]) < hole[2:] / 2).all()
    tips, push, bad = _hold(arm, hole[:2] + [0.0, -0.020], -depth, 300)  # flat board, pressed 15 mm "into" it
    assert not bad.any() and np.isfinite(tips).all()
    assert tips[:, 2].min() > -5e-4                                # no tunnelling through the top
    assert push[-1] > 20.0                                         # it really pushes


def test_actor_descent_into_a_hole_touches_its_floor():
    """The servo's own -z spikes take a plug that enters a hole untouched down to the floor, where the contact fires."""
    arm = A.make_arm(A.load_config(overrides=["insertion.enabled=true", 'insertion.opening="plug"']))
    hole, depth = np.array(arm.spec.holes[ETH]), arm.spec.insertion.depth
    s = A.reset(arm, np.random.default_rng(SEED))
    for _ in range(200):                                            # over the hole's centre, 5 mm above the top
        v = np.clip((np.array([*hole[:2], 0.005]) - s.x_des) / arm.spec.control_dt, -0.05, 0.05)
        s, o = A.step_native_velocity(arm, s, v, _still(0))
    down = np.array([1, 0, 0, 0, 0], np.int32)                      # the actor's -z neuron alone
    for _ in range(1000):
        s, o = A.step_native(arm, s, down, _still(0))
        if bool(o.contact):
            break
    assert bool(o.contact) and not bool(o.bad)
    assert o.tip_pos[2] == pytest.approx(-depth, abs=1e-3)          # the floor, not the -3 mm servo floor
    assert int(o.socket) == ETH


def test_search_inserts_from_a_few_mm_off(arm):
    hole = np.array(arm.spec.holes[ETH])
    c = arm.spec.insertion
    for k, off in enumerate(([0.002, 0.0], [-0.003, 0.0], [0.002, 0.002])):
        rng = np.random.default_rng(SEED + k)
        s, o = I.descend_to_contact(arm, A.reset(arm, rng), hole[:2] + off, 0.005, 3000, _still)
        assert bool(o.contact) and o.tip_pos[2] > 0.0                # landed on the edge, not in the hole
        r = I.run_insertion(arm, s, o, ETH, 30.0, rng, _still)
        assert r.inserted and 0 < r.time_s <= 30.0 and not r.bad, (off, r.time_s)
        assert r.peak_force_n <= c.max_force, r.peak_force_n
        assert r.tip[-1, 2] < -c.insert_depth


def test_far_off_does_not_insert_and_never_exceeds_the_force_limit(arm):
    hole = np.array(arm.spec.holes[ETH])
    rng = np.random.default_rng(SEED)
    s, o = I.descend_to_contact(arm, A.reset(arm, rng), hole[:2] + [0.0, -0.020], 0.005, 3000, _still)
    r = I.run_insertion(arm, s, o, ETH, 30.0, rng, _still)
    assert r.inserted is False and np.isnan(r.time_s) and not r.bad              # a plain bool (JSON-safe)
    assert len(r.tip) == 1500 and r.tip[:, 2].min() > -5e-4
    assert 0.5 * arm.spec.insertion.target_force < r.peak_force_n <= arm.spec.insertion.max_force


def test_a_straight_landing_pushes_in_proportion_to_its_speed_and_under_the_limit(arm):
    xy = np.array(arm.spec.holes[ETH])[:2] + [0.0, -0.020]                      # on the flat top
    push = {v: float(I.descend_to_contact(arm, A.reset(arm, np.random.default_rng(SEED)), xy, v, 6000, _still)[1].push_max)
            for v in (0.005, 0.0025)}
    assert 1.5 < push[0.005] / push[0.0025] < 2.5                                # the impact scales with the speed
    assert push[0.005] < 0.6 * arm.spec.insertion.max_force                      # the servo's 5 mm/s: ~4 N


def test_vibration_stops_at_the_first_touching_substep():
    """With `insertion.vibrate` off, forces after a substep whose FT reading is a contact are not applied."""
    late = np.zeros((10, 3))
    late[1:, :2] = 30.0                      # large forces from the second substep on; the plug touches from the first
    for vibrate, same in ((False, True), (True, False)):
        arm = A.make_arm(A.load_config(overrides=["insertion.enabled=true", f"insertion.vibrate={str(vibrate).lower()}"]))
        s, o = I.descend_to_contact(arm, A.reset(arm, np.random.default_rng(SEED)), [0.0, -0.02], 0.005, 3000, _still)
        assert bool(o.contact)
        v = np.array([0.0, 0.0, -0.005])     # still pressing down
        _, still = A.step_native_velocity(arm, s, v, _still(0))
        _, shaken = A.step_native_velocity(arm, s, v, late)
        assert bool(still.contact) and bool(shaken.contact)
        assert np.array_equal(still.tip_pos, shaken.tip_pos) == same, vibrate
        assert (float(shaken.push_max) == float(still.push_max)) == same, vibrate


def test_search_action_force_rules():
    c = ins.InsertionConfig(enabled=True)
    s = ins.SearchState(np.zeros(2), np.array([[0.001, 0.0]]), 1.0)
    free = ins.search_action(c, s, np.array([0, 0, 0.01]), 0.0, np.zeros(3), 0.0, 0.02)
    assert free[2] == pytest.approx(-min(c.force_gain * c.target_force, c.speed_z))  # descends in free space
    assert free[0] == pytest.approx(min(c.speed_xy, 0.001 / 0.02)) and free[1] == 0.0
    hard = ins.search_action(c, s, np.array([0, 0, 0.0]), c.max_force + 1, np.zeros(3), 0.0, 0.02)
    assert hard[2] == c.speed_z                                                   # over the limit: up
    sunk = ins.search_action(c, s, np.zeros(3), c.max_force + 1, np.array([0, 0, -0.002]), 0.0, 0.02)
    assert sunk[2] == pytest.approx(0.002 / 0.02)                                 # target back to the tip
    deep = ins.search_action(c, s, np.array([0, 0, -0.002]), 0.0, np.zeros(3), 0.0, 0.02)
    assert deep[0] == deep[1] == 0.0                                              # in a hole: xy holds
    spiral = ins.search_init(ins.InsertionConfig(search="spiral"), [0.01, 0.02], np.random.default_rng(0))
    steps = np.linalg.norm(np.diff(spiral.points, axis=0), axis=1)
    assert np.allclose(spiral.points[0], [0.01, 0.02]) and steps[5:].max() < 1.5 * 0.0005


def test_mjx_compiles_the_holed_model():
    """The holed model is MJX-supported (boxes, planes, capsules) and MJX kinematics agree at home."""
    import jax.numpy as jnp
    from mujoco import mjx
    arm = A.make_arm(A.load_config(overrides=["insertion.enabled=true", 'backend="mjx"']))
    assert arm.mjx_model.ngeom == arm.mj_model.ngeom
    d = mjx.kinematics(arm.mjx_model, mjx.make_data(arm.mjx_model).replace(qpos=jnp.asarray(arm.home_q)))
    np.testing.assert_allclose(np.asarray(d.site_xpos[arm.spec.tip_site]),
                               A.forward_kinematics(arm, arm.home_q).tip_pos, atol=1e-5)
    import jax                                # the step with the vibration stop at the first touch traces
    native = A.make_arm(A.load_config(overrides=["insertion.enabled=true"]))
    s = jax.tree.map(jnp.asarray, A.reset(native, np.random.default_rng(SEED)))
    _, obs = jax.eval_shape(lambda st: A.step_mjx(arm, st, jnp.zeros(5, jnp.int32), jnp.zeros((10, 3))), s)
    assert obs.tip_pos.shape == (3,) and obs.push_max.shape == ()


def test_search_computes_the_same_in_jax_as_in_numpy():
    """The search policy and reflexes run on host numpy (native) and traced in JAX (the MJX step) alike."""
    import jax
    import jax.numpy as jnp
    c = ins.InsertionConfig(enabled=True)
    r = np.random.default_rng(SEED)
    search = ins.search_init(c, [0.01, -0.02, 0.0], r)
    hole = np.array([0.01, -0.02, 0.0178, 0.0157])
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    act = jax.jit(lambda s, tip, push, x, t: ins.search_action(c, s, tip, push, x, t, 0.02))
    for _ in range(40):
        tip = [0.01, -0.02, 0.0] + r.normal(0, [0.004, 0.004, 0.002])
        x_des = tip + r.normal(0, 0.002, 3)
        push, t = r.uniform(0, 14), r.uniform(0, 70)
        want = ins.search_action(c, search, tip, push, x_des, t, 0.02)
        got = act(jax.tree.map(f32, search._replace(period=np.float32(search.period))), f32(tip), f32(push), f32(x_des), f32(t))
        np.testing.assert_allclose(np.asarray(got), want, rtol=1e-4, atol=1e-6)
        assert bool(ins.inserted(c, f32(hole), f32(tip))) == bool(ins.inserted(c, hole, tip))
    pts = ins.search_init(c, f32([0.01, -0.02]), jax.random.PRNGKey(0)).points
    assert pts.shape == search.points.shape and np.allclose(pts[0], [0.01, -0.02])
    assert 0.5 * c.sigma < float(jnp.std(pts[1:] - pts[0])) < 2 * c.sigma


def test_insertion_result_from_an_mjx_log(arm):
    """`insertion_from_log` reads an MJX log's insertion phase by the native loop's rules."""
    from types import SimpleNamespace
    from neurojax.experiments import closed_loop as trial
    T, c, n = 20, 5, 6                                   # contact at step 5, search steps 6..11
    hole = np.array(arm.spec.holes[ETH])
    tip = np.tile([*(hole[:2] + [0.03, 0.0]), 0.0], (1, T, 1))
    tip[0, c + n, :] = [*hole[:2], -0.006]               # the last search step ends in the hole
    push = np.zeros((1, T), np.float32)
    push[0, [c, c + 1, c + 2, c + 4]] = [6.0, 8.0, 3.0, 4.5]
    contact, search = np.zeros((1, T), bool), np.zeros((1, T), bool)
    contact[0, c], search[0, c + 1:c + 1 + n] = True, True
    log = trial.StepLog(np.zeros((1, T, 1), np.uint8), tip, contact, np.full((1, T), -1), np.zeros((1, T), bool),
                        np.arange(T)[None] <= c, push, search)
    env = SimpleNamespace(arm=arm)
    r = trial.insertion_from_log(env, log, 0, "ethernet")
    assert r.inserted and r.time_s == pytest.approx(n * arm.spec.control_dt) and not r.bad
    assert r.impact_force_n == 8.0 and r.peak_force_n == 4.5 and len(r.tip) == n
    tip[0, c + n, 2] = -0.004                            # not deep enough: not inserted
    assert not trial.insertion_from_log(env, log, 0, "ethernet").inserted
    assert trial.insertion_from_log(env, log._replace(contact=np.zeros((1, T), bool)), 0, "ethernet") is None


def test_mjx_trials_search_inside_the_step():
    """`--insertion` on MJX builds an Env whose step runs the search (no compile here: the build and its errors)."""
    from neurojax.experiments import trials as cmd
    from neurojax.experiments.env import make_env
    cfg = cmd.TrialsConfig(backend="mjx", rig="cpu", time_limit_s=1.0, insertion_s=30.0,
                           overrides=cmd.Overrides.route(['insertion.policy="spiking"']))
    env = cmd.build_env(cfg)[0]
    assert env.arm.spec.insertion.enabled and env.search_steps == 1500 and env.actor_cfg is not None
    with pytest.raises(ValueError, match="insertion.enabled"):
        make_env(A.make_arm(A.load_config(overrides=['backend="mjx"'])), env.pipe, env.rig, 1.0, 30.0)


@pytest.mark.gpu
@pytest.mark.parametrize("policy", ["classical", "spiking"])
def test_mjx_step_searches_from_a_landing_and_inserts(policy):
    """From a native landing 2 mm off the Ethernet hole, the MJX closed-loop step runs the search (the classical
    spiral, or the fixed-point spiking actor) until the plug is in: the trial then ends."""
    import jax
    import jax.numpy as jnp
    from neurojax.experiments import closed_loop as trial
    from neurojax.experiments import env as E
    from neurojax.experiments import trials as cmd
    cfg = cmd.TrialsConfig(backend="mjx", rig="cpu", time_limit_s=0.1, insertion_s=6.0,
                           overrides=cmd.Overrides.route(['insertion.search="spiral"', f'insertion.policy="{policy}"']))
    env = cmd.build_env(cfg)[0]
    native = A.make_arm(A.load_config(overrides=["insertion.enabled=true", 'insertion.search="spiral"']))
    hole = np.array(native.spec.holes[ETH])
    s, o = I.descend_to_contact(native, A.reset(native, np.random.default_rng(SEED)), hole[:2] + [0.002, 0.0],
                                0.005, 3000, _still)
    st = E.reset(env, jax.random.PRNGKey(5), jnp.asarray(env.pipe.user_input("ethernet")))
    st = E.searching_from(env, st, s, o, jax.random.PRNGKey(0))
    end, out = jax.jit(lambda st: trial.rollout(env, st, env.search_steps + 5))(st)
    n = int(np.asarray(out.search).sum())
    tips = np.asarray(out.tip)
    assert bool(end.done) and not np.asarray(out.bad).any() and not np.asarray(out.active).any()
    assert 0 < n < env.search_steps and np.asarray(out.search)[:n].all()          # stopped early: inserted
    assert ins.inserted(env.arm.spec.insertion, hole, tips[n - 1])
