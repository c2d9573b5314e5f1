"""Closed-loop trials (neurojax/experiments/closed_loop.py, neurojax trials): plumbing, contact, resume, NaN trials.

Behaviour (search -> servo -> contact on the target) is not asserted: the current pipeline rarely
reaches contact within a test-sized time limit (docs/trials.md, measured sweep). What the behaviour
test needs: a trained classifier (neurojax/data/classifier.npz) and a pipeline tuning under which a
trial servoes to contact in a few simulated seconds.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from neurojax.sweeps import store as sweep
from neurojax.experiments import trials as cmd
from neurojax.experiments import closed_loop as trial

WEIGHTS = Path(__file__).resolve().parents[1] / "neurojax" / "data" / "classifier.npz"
STAND_IN = Path("/tmp/cls_random.npz")


def _weights() -> list[str]:
    if WEIGHTS.is_file():
        return []
    if STAND_IN.is_file():
        return [f"classifier.weights='{STAND_IN}'"]
    pytest.skip("no classifier weights (neurojax/data/classifier.npz) and no stand-in")


def _args(time_limit: float, sets: list[str]) -> cmd.TrialsConfig:
    return cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=time_limit,
                            overrides=cmd.Overrides.route(_weights() + sets))


@pytest.fixture(scope="module")
def loop():
    return cmd.build_loop(_args(0.2, []))[0]   # 10 control steps


def test_actor_spikes_drive_the_arm_to_contact():
    """Plumbing: with every actor neuron forced on (EB2 intention always on, vth 1) the +-x, +-y
    commands cancel and -z remains, so inside the loop the arm descends until the FT contact ends it."""
    sets = ["nsm.precondition_to_eb2=0", "nsm.eb2_intention.u0=0", "actor.from_eb2=100", "actor.neuron.vth=1", "robot.controller.speed_z=0.05"]
    lp, _ = cmd.build_loop(_args(3.0, sets))
    log = trial.run_native(lp, [0, 1], ["usb", "hdmi"])
    for i, target in enumerate(["usb", "hdmi"]):
        n = int(log.active[i].sum())
        actor = trial.unpack(lp, log.packed[i, :n])["actor"]
        assert actor[5:].all(), "every actor neuron should spike every step once EB2 is on"
        rec = trial.record(lp, log, i, target)
        assert rec["contact"] and not rec["bad"]
        assert n < lp.steps, "the trial must end at contact, not at the time limit"
        tip = log.tip[i, :n]
        assert tip[-1, 2] < tip[0, 2] - 0.05, "the plug tip must have descended ~6 cm"
        assert np.abs(tip[-1, :2] - tip[0, :2]).max() < 5e-3, "x/y commands cancel: little lateral drift"
        assert rec["time_to_contact_s"] == pytest.approx(n * lp.arm.spec.control_dt)
        assert rec["success"] == (rec["contact_socket"] == target)
        assert np.isfinite(rec["offset_mm"])


def test_nan_trial_is_recorded_as_failure(loop, tmp_path):
    """A trial whose arm state turns NaN is frozen and recorded (bad, not success); the sweep goes on."""
    def poison(i, t, state):
        if i == 1 and t == 3:
            return dataclasses.replace(state, qpos=state.qpos * np.nan)
        return state

    items = cmd.make_items(2, "usb", 0, loop.pipe.classes)
    recs = sweep.run_sweep(cmd.chunk_runner(loop, perturb=poison), items, tmp_path, chunk_size=2, resume=False,
                           key_fields=("trial",), progress=False)
    assert [r["bad"] for r in recs] == [False, True]
    assert recs[1]["success"] is False and recs[1]["steps"] == 4
    assert recs[0]["steps"] == loop.steps
    summary = cmd.summarize(recs)
    assert summary["n_trials"] == 2 and summary["servo_success_rate"]["value"] == 0.0


def test_resume_after_interruption(loop, tmp_path):
    """Kill after the first chunk, resume: every trial recorded once, same records as one run."""
    items = cmd.make_items(4, "random", 3, loop.pipe.classes)
    full = sweep.run_sweep(cmd.chunk_runner(loop), items, tmp_path / "full", chunk_size=2, resume=False,
                           key_fields=("trial",), progress=False)
    run_chunk, calls = cmd.chunk_runner(loop), []

    def dies_on_second(chunk):
        calls.append(len(chunk))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return run_chunk(chunk)

    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(dies_on_second, items, out, chunk_size=2, resume=False, key_fields=("trial",), progress=False)
    assert sweep.read_records_count(out / "records.csv") == 2
    resumed = sweep.run_sweep(run_chunk, items, out, chunk_size=2, resume=True, key_fields=("trial",),
                              progress=False)
    assert [r["trial"] for r in resumed] == [0, 1, 2, 3]
    cells = lambda recs: [{k: sweep.encode_cell(v) for k, v in r.items()} for r in recs]  # noqa: E731 (NaN != NaN)
    assert cells(resumed) == cells(full)


def test_items_and_overrides():
    items = cmd.make_items(5, "random", 0, ("usb", "ethernet", "hdmi", "displayport"))
    assert [it["seed"] for it in items] == [0, 1, 2, 3, 4]
    with pytest.raises(ValueError):
        cmd.make_items(2, "vga", 0, ("usb",))
    assert cmd.Overrides.route(["camera.width=160", "robot.controller.speed_z=0.1", "actor.z_radius=3"]) == (
        cmd.Overrides(("actor.z_radius=3",), ("controller.speed_z=0.1",), ("camera.width=160",)))
