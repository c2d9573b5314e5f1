"""Servo tracking: during EB2 the selective peak follows a drifting scene; without tracking it freezes."""
import jax
import numpy as np
import pytest

from neurojax.paper import build_pipeline, load_config
from neurojax.experiments.drift import drift, follow_error
from neurojax.experiments.home_pose import load_rig, make_home_events, run_home

STEPS, START, V = 400, 80, (-0.08, -0.08)  # EB2 starts near step 72 on seed 0 (usb)


@pytest.fixture(scope="module")
def moving():
    cfg = load_config()
    ev = np.asarray(jax.jit(make_home_events(load_rig(cfg.run.scene)), static_argnums=1)(jax.random.PRNGKey(0), STEPS))
    return drift(ev, START, V)


def _error(moving, period: int) -> float:
    pipe = build_pipeline(load_config(None, [f"tracking.period={period}"]), probes=("selective.s",))
    sel = run_home(pipe, moving, "usb")["selective.s"].reshape(STEPS, 80, 80)
    err = follow_error(sel, START, V)[3]
    assert err is not None, "the peak vanished"
    return err


def test_drift_shifts_frames():
    ev = np.zeros((5, 8, 8), bool)
    ev[:, 4, 4] = True
    out = drift(ev, 1, (-1.0, 1.0))
    assert out[0, 4, 4] and out[1, 4, 4] and out[3, 2, 6] and out.sum() == 5


def test_peak_follows_the_socket_with_tracking_and_freezes_without(moving):
    assert load_config().tracking.period > 0
    frozen, tracked = _error(moving, 0), _error(moving, load_config().tracking.period)
    assert frozen > 20           # the paper's DNF alone: the peak stays where it formed (~33 px off)
    assert tracked < 8           # renewed inside its window it follows, a few px behind
