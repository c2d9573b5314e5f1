"""The closed-loop environment (neurojax/experiments/env.py): a pytree whose arrays are leaves, stacked
environments vmapped like a batch (the native think step on the CPU), and on MJX scan points stacked
into one program (`run_points`, marked gpu: minutes of compile on a CPU)."""
from __future__ import annotations

import jax
import numpy as np
import pytest

from neurojax.experiments import closed_loop as trial
from neurojax.experiments import trials as cmd

STEPS = 3


def _env(sets=(), backend="mjx"):
    cfg = cmd.TrialsConfig(backend=backend, rig="cpu", time_limit_s=STEPS * 0.02, overrides=cmd.Overrides.route(list(sets)))
    return cmd.build_env(cfg)[0]


@pytest.fixture(scope="module")
def native_envs():
    return _env(backend="native"), _env(["input.neuron.vth=2"], backend="native")


def test_stacked_environments_vmap_like_a_batch(native_envs):
    """Five think steps of two environments stacked (`stack_envs`, vmapped over points) equal each run alone."""
    import jax.numpy as jnp
    from robot import arm as rarm
    base, vth = native_envs
    ks = trial.trial_keys(3)
    forces = np.asarray(trial.vibrations(base, ks[3][None], jnp.int32(0)), float)[0]
    _, o = rarm.step_native(base.arm, rarm.reset(base.arm, ks[0]), np.zeros(5, np.int32), forces)
    cam = (jnp.asarray(o.cam_pos)[None], jnp.asarray(o.cam_mat)[None])
    user = jnp.asarray(base.pipe.user_input("usb"))[None]
    no = jnp.zeros(1, bool)

    def run(env):
        sensor = trial.init_sensors(env, ks[1][None], ks[4][None], *cam)
        net = jax.tree.map(lambda a: a[None], env.pipe.net.state)
        packed = []
        for t in range(1, 6):
            net, sensor, _, p, _ = trial.think_batch(env, net, sensor, ks[2][None], ks[4][None], ks[3][None],
                                                     jnp.int32(t), *cam, user, no, no)
            packed.append(p)
        return jnp.stack(packed)

    together = jax.vmap(run)(trial.stack_envs([base, vth]))
    for k, env in enumerate((base, vth)):
        assert np.array_equal(np.asarray(together[k]), np.asarray(run(env)))
    assert not np.array_equal(np.asarray(together[0]), np.asarray(together[1]))
    with pytest.raises(ValueError, match="another structure"):
        trial.stack_envs([base, _env(["relational.servo_gate_radius=0"], backend="native")])


@pytest.fixture(scope="module")
def envs():
    # the second point changes parameter values only (the input population's threshold), not the wiring
    return _env(), _env(["input.neuron.vth=2"]), _env(["relational.servo_gate_radius=0"])


def test_env_is_a_pytree_whose_arrays_are_leaves(native_envs):
    env = native_envs[0]
    leaves = jax.tree.leaves(env)
    for part in (env.pipe.net.params, env.pipe.net.state, env.board, env.cam, env.dvs_params, env.arm.home_q):
        first = jax.tree.leaves(part)[0]
        assert any(a is first for a in leaves), "network, world and arm arrays are leaves, not constants"
    again = jax.tree.map(lambda a: a, env)
    assert jax.tree.structure(again) == jax.tree.structure(env), "static part compared by identity"
    assert jax.tree.structure(native_envs[1]) != jax.tree.structure(env), "another build is another static part"


@pytest.mark.gpu
def test_points_of_one_structure_run_as_one_program(envs):
    """Two points that differ in values only run stacked in one program, each getting the log it gets
    alone; a point whose wiring differs (the servo gate off: shorter kernels, no EB2 taps) has another structure."""
    base, vth, radius = envs
    assert trial.structure_key(base) == trial.structure_key(vth)
    assert trial.structure_key(base) != trial.structure_key(radius)
    seeds, targets = [3, 4], ["usb", "hdmi"]
    together = trial.run_points([base, vth], seeds, targets)
    alone = trial.run_mjx(vth, seeds, targets)
    for a, b in zip(alone, together[1]):
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    assert together[0].active[:, :STEPS].all() and np.isfinite(together[0].tip[:, :STEPS]).all()
    assert not np.array_equal(together[0].packed, together[1].packed), "the points must not run the same params"
