"""The camera-mount vibration forces (robot/controller.py `vibration_forces`): the white model's draws and
the vibrator's rotating force, and what a trials run records about them."""
from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from robot import controller as ctl

KEY = jax.random.PRNGKey(7)


def test_white_forces_are_the_keyed_gaussian_draws():
    cfg = ctl.ControllerConfig()
    f = np.asarray(ctl.vibration_forces(cfg, KEY, 5, 10, 0.002))
    draw = np.asarray(jax.random.normal(jax.random.fold_in(KEY, 5), (10, 2))) * np.asarray(cfg.vibration_std)
    np.testing.assert_allclose(f[:, :2], draw, rtol=1e-6)
    assert (f[:, 2] == 0).all()
    assert not np.allclose(f, np.asarray(ctl.vibration_forces(cfg, KEY, 6, 10, 0.002)))


def test_the_vibrator_turns_at_its_rate_with_its_amplitude():
    cfg = dataclasses.replace(ctl.ControllerConfig(), vibration="vibrator", vibrator_force=(150.0, 150.0),
                              vibrator_hz=100.0)
    steps = [np.asarray(ctl.vibration_forces(cfg, KEY, t, 10, 0.002)) for t in range(3)]
    f = np.concatenate(steps)
    np.testing.assert_allclose(np.hypot(f[:, 0], f[:, 1]), 150.0, rtol=1e-4)
    angle = np.unwrap(np.arctan2(f[:, 1], f[:, 0]))
    np.testing.assert_allclose(np.diff(angle), 2 * np.pi * 100.0 * 0.002, atol=1e-3)  # continuous across steps
    other = np.asarray(ctl.vibration_forces(cfg, jax.random.PRNGKey(8), 0, 10, 0.002))
    assert not np.allclose(other, steps[0]), "the phase is drawn per trial"


def test_trials_record_which_vibration_shook_the_camera():
    """meta.json names the model; with the vibrator the physics alone moves the camera (no tremor added)."""
    import jax.numpy as jnp
    from neurojax.experiments import trials as cmd
    from neurojax.experiments.env import poses
    env, info = cmd.build_env(cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=0.1,
                                               overrides=cmd.Overrides.route(['controller.vibration="vibrator"'])))
    assert info["vibration"] == "vibrator 165/165 N at 100 Hz"
    n = env.arm.spec.n_substeps
    pos, mat = jnp.ones((n, 3)) * 0.1, jnp.broadcast_to(jnp.eye(3), (n, 3, 3))
    p = poses(env, pos, mat, KEY, jnp.float32(3.0))
    assert np.array_equal(np.asarray(p.pos), np.asarray(pos[np.array(env.sub_idx)])), "no tremor with the vibrator"
    _, info = cmd.build_env(cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=0.1))
    assert info["vibration"] == "white forces 1.5/4 N + tremor 0.2 mm at 100 Hz"
    with pytest.raises(ValueError, match="vibration"):
        cmd.build_env(cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=0.1,
                                       overrides=cmd.Overrides.route(['controller.vibration="shaker"'])))
