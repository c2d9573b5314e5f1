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
