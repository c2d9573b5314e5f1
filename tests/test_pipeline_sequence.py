"""The whole pipeline at the home pose, end to end, as `neurojax run` runs it (one seed each).

These pin the paper's sequence on one seed: the many-seed statistics are in docs/reproduction.md.
The ethernet run uses seed 1: on seed 0 the shipped classifier's peak returns to displayport after
hdmi (the memory's -5 does not always keep a peak off the densest socket; about 1 in 6 seeds).
"""
import json

import pytest

from neurojax.cli import main


@pytest.fixture(scope="module")
def usb(tmp_path_factory):
    out = tmp_path_factory.mktemp("usb")
    assert main(["run", "--target", "usb", "--steps", "120", "--seed", "0", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_usb_is_found_first_and_the_actor_points_bottom_right(usb):
    out, s = usb
    assert s["peak_location"] == "usb" and s["visited"][0] == "usb"
    assert s["first_dnf_spike_step"] < s["peak_formed_step"] < s["cos_step"] < s["eb2_onset_step"]
    assert s["final_selection"] == "usb" and s["cod_steps"] == []
    assert s["actor_output"] == [0, 1, 0, 1, 0]
    assert (out / "raster.png").stat().st_size > 20_000 and (out / "traces.npz").is_file()
    assert s["events_per_socket"]["usb"] > s["events_per_socket"]["ethernet"]


def test_ethernet_is_found_after_mismatches_and_the_memory_moves_the_peak(tmp_path):
    assert main(["run", "--target", "ethernet", "--steps", "300", "--seed", "1", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["cod_steps"] and s["cod_steps"][0] < s["cos_step"]
    assert len(s["visited"]) == len(set(s["visited"])) >= 2  # each CoD moves the peak to a new socket
    assert s["visited"][-1] == "ethernet" == s["final_selection"]
    assert s["actor_output"] == [0, 1, 0, 0, 1]


def test_the_chunked_run_equals_one_compiled_call():
    """`neurojax run` senses and simulates a chunk of steps per call (progress, Ctrl-C between calls):
    its events and every probe equal one `make_home_events` + `run_home` call, bit for bit."""
    import jax
    import numpy as np

    from neurojax.experiments import home_pose as home
    from neurojax.experiments.closed_loop import CPU_RIG
    from neurojax.paper import build_pipeline, load_config

    cfg = load_config(None)
    rig = home.load_rig(cfg.run.scene, CPU_RIG)
    pipe = build_pipeline(cfg, probes=("selective.s", "memory.v", "eb1_cod.s", "actor.s"))
    key, steps = jax.random.PRNGKey(3), 23   # 3 chunks of 10, the last cut
    done = []
    events, out = home.sense_and_run(pipe, rig, key, steps, "ethernet", done.append)
    ref_events = np.asarray(jax.jit(home.make_home_events(rig), static_argnums=1)(key, steps))
    ref = home.run_home(pipe, ref_events, "ethernet")
    assert done == [10, 20, 23] and np.array_equal(events, ref_events)
    assert out.keys() == ref.keys() and all(np.array_equal(out[k], ref[k]) for k in ref)
