"""Closed-env behaviour on the CPU rig: four trials on fixed development seeds search, classify, servo and
touch the board in the NSM's order, and their statistics stay inside a stated band.

The band is wide on purpose (4 trials): it fails when the env stops reaching the board or the state
machine's order breaks, not on one trial's luck. Seeds 0..3 are the first items of `neurojax trials --seed 0`.
"""
import pytest

from neurojax.experiments import trials as T

STEP_S = 0.02


@pytest.fixture(scope="module")
def records():
    env, _ = T.build_env(T.TrialsConfig(backend="native", rig="cpu", time_limit_s=30.0))
    items = T.make_items(4, "random", 0, env.pipe.classes)
    return T.chunk_runner(env)(items)


def test_trials_reach_the_board(records):
    # 30 s CPU-rig trials reach a contact 68 % of the time (87 / 128, docs/results/classifier_inloop/seeds300000):
    # at that rate 2 of 4 hold with 90 % probability, while a broken env reaches none
    assert sum(r["contact"] for r in records) >= 2
    assert not any(r["bad"] for r in records)


def test_nsm_order_search_classify_servo_contact(records):
    for r in records:
        if not r["contact"]:
            continue
        assert r["n_classifications"] >= 1 and r["visited"], r
        assert 0 < r["eb1_cos_step"] < r["eb2_onset_step"], r          # CoS of the search, then the servo intention
        assert r["eb2_onset_step"] < r["time_to_contact_s"] / STEP_S, r   # the descent starts after EB2


def test_statistics_inside_the_band(records):
    summary = T.summarize(records)
    assert 1 <= sum(r["success"] for r in records) <= 4
    assert summary["classification_accuracy"]["value"] >= 0.3
    assert 10.0 <= summary["mean_time_to_contact_s"]["value"] <= 30.0
