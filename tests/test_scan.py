"""Parameter scans (neurojax/sweeps/scan.py, neurojax scan): points, validation, structure groups, batching.

The batching test is the contract: a point run inside a batch of points x seeds x targets gives
exactly the spikes of the same point run alone (`pipeline.home.run_home`), and the row metrics read
off the device-side summaries agree with `pipeline.timeline.timeline` on those spikes.
"""
from __future__ import annotations

import dataclasses

import argparse
import json

import jax.numpy as jnp
import numpy as np
import pytest

from neurojax.sweeps import scan, store as sweep
from neurojax.paper import build_pipeline
from neurojax.experiments import home_pose as home
from neurojax.paper import timeline as timeline_rules
from neurojax.paper.timeline import timeline
from neurojax.experiments import closed_loop as rtrial

STEPS = 40


def test_grid_points_are_the_product_in_order():
    keys, pts = scan.make_points(["inhibitor.to_selective=-10,-20", "selective.kernel.width_exc=[10.0,10.0],[12.0,12.0]"])
    assert keys == ["inhibitor.to_selective", "selective.kernel.width_exc"]
    assert [p["point"] for p in pts] == [0, 1, 2, 3]
    assert pts[1] == {"point": 1, "inhibitor.to_selective": -10, "selective.kernel.width_exc": [12.0, 12.0]}
    assert scan.point_overrides(pts[1], keys) == ["inhibitor.to_selective=-10",
                                                  "selective.kernel.width_exc=[12.0, 12.0]"]


def test_random_points_keep_integers_integers():
    keys, pts = scan.make_points(random=["inhibitor.to_selective=-40:-5", "selective.kernel.amp_exc=4:8.0"],
                                 n_random=20, seed=1)
    assert len(pts) == 20
    assert all(isinstance(p["inhibitor.to_selective"], int) and -40 <= p["inhibitor.to_selective"] <= -5 for p in pts)
    assert all(isinstance(p["selective.kernel.amp_exc"], float) and 4 <= p["selective.kernel.amp_exc"] <= 8 for p in pts)
    assert pts == scan.make_points(random=["inhibitor.to_selective=-40:-5", "selective.kernel.amp_exc=4:8.0"],
                                   n_random=20, seed=1)[1]


@pytest.mark.parametrize("grid, random, n, match", [
    ([], [], 0, "nothing to scan"),
    (["a.b=1"], ["a.c=1:2"], 3, "either"),
    (["a.b"], [], 0, "section.key"),
    ([], ["a.b=2:1"], 3, "hi < lo"),
    ([], ["a.b=1:2"], 0, "--points"),
    (["run.steps=10,20"], [], 0, "--steps"),
])
def test_bad_scan_arguments_raise(grid, random, n, match):
    with pytest.raises(ValueError, match=match):
        scan.make_points(grid, random, n)


@pytest.mark.parametrize("grid, match", [
    ("selective.kernel.bogus=1,2", "selective.kernel.bogus: unknown key"),
    ("selective.neuron.vth=30,1.5", "selective.neuron.vth must be an integer"),
    ("inhibitor.to_selective=-20,-1000", "inhibitor.to_selective = -1000 is outside"),
    ("camera.width=160", "camera.width: home scans share one event stream"),
])
def test_bad_key_or_value_is_named_before_anything_is_built(grid, match, monkeypatch):
    built = []
    monkeypatch.setattr(scan, "structure_key", lambda net: built.append(net) or "x")
    keys, pts = scan.make_points([grid])
    with pytest.raises(ValueError, match=match):
        scan.HomeScan(keys, pts)
    assert not built, "validation must finish before any pipeline is built or traced"


def test_structure_groups_split_on_static_structure_only():
    """A weight value is data (same program); a kernel that loses all its taps is new structure."""
    keys, pts = scan.make_points(["inhibitor.to_selective=-10,-30", "selective.kernel.amp_exc=0.0,6.0"])
    hs = scan.HomeScan(keys, pts)
    g = {(p["inhibitor.to_selective"], p["selective.kernel.amp_exc"]): hs.group[p["point"]] for p in pts}
    assert g[(-10, 6.0)] == g[(-30, 6.0)]
    assert g[(-10, 0.0)] == g[(-30, 0.0)]
    assert g[(-10, 0.0)] != g[(-10, 6.0)]
    assert hs.n_groups == 2
    order = [hs.group[p["point"]] for p in hs.ordered(pts)]
    assert order == sorted(order, key=order.index), "ordered() keeps each group contiguous"


@pytest.fixture(scope="module")
def batched():
    rig = home.load_rig("rig_cpu.toml")
    trials = scan.make_home_trials(rig, [3], ["usb", "hdmi"], STEPS)
    keys, pts = scan.make_points(["inhibitor.to_selective=-10,-30,-20"])
    hs = scan.HomeScan(keys, pts, trials, chunk=2, energy_steps=8)
    return hs, pts


def test_batched_point_equals_the_point_run_alone(batched):
    hs, pts = batched
    pipes, out = hs.run_points([1, 2])   # two points of one group in one compiled call
    assert out["packed"].shape[:4] == (2, 1, 2, STEPS)
    cfg = hs.cfgs[2]
    p0 = build_pipeline(cfg)
    alone = dataclasses.replace(p0, net=p0.net.probe(home.probes_for(p0.net.spec.populations)))
    ref = home.run_home(alone, jnp.asarray(hs.trials.events[0]), "hdmi")
    spikes = scan.unpack(pipes[1], out["packed"][1, 0, 1])
    for k, v in spikes.items():
        np.testing.assert_array_equal(v, ref[f"{k}.s"], err_msg=k)
    other = scan.unpack(pipes[0], out["packed"][0, 0, 1])
    assert any(not np.array_equal(other[k], v) for k, v in spikes.items()), "points must differ"
    # metrics from the device-side summaries = timeline() on the full spikes
    tl = timeline(spikes, alone.classes, hs.trials.labels, alone.classifier_out, cfg.run.peak_min)
    m = scan.home_metrics({k: v[1, 0, 1] for k, v in out.items()}, alone.classes, cfg.run.peak_min)
    for k in ("final_selection", "visited", "cos_step", "eb2_onset_step"):
        assert m[k] == tl[k], k
    onset = tl["eb2_onset_step"] or STEPS + 1
    assert m["n_classifications"] == sum(c["step"] < onset for c in tl["classifications"])
    seen = timeline_rules.seen_sockets(timeline_rules.peak_sockets(m_counts := timeline_rules.socket_counts(
        spikes["selective"], hs.trials.labels, len(alone.classes)), cfg.run.peak_min), tl["visited"], tl["visit_steps"],
        alone.classes)
    assert m["n_correct"] == timeline_rules.score_classifications(tl["classifications"], seen, alone.classes,
                                                                  tl["eb2_onset_step"])[1]
    assert m_counts.shape == (STEPS, len(alone.classes))
    assert m["spikes_per_step"] == pytest.approx(sum(v.sum() for v in spikes.values()) / STEPS)


def test_chunk_rows_padding_and_one_compile(batched, tmp_path):
    hs, pts = batched
    compiles = hs.timing.compiles
    table = sweep.run_sweep(hs.run_chunk, hs.ordered(pts), tmp_path, chunk_size=3, resume=False,
                            key_fields=("point",), progress=False)
    assert [r["point"] for r in table] == [0, 1, 2]
    assert hs.timing.compiles == max(compiles, 1), "a padded last chunk reuses the compiled program"
    targets = [g for _ in hs.trials.seeds for g in hs.trials.targets]
    for r in table:
        hits = sum(f == t for f, t in zip(r["final_selections"], targets))
        assert r["trials"] == 2 and r["final_selection_rate"] == hits / 2
        assert r["spikes_per_step"] > 0 and r["energy_mj"] > 0
        assert len(r["final_selections"]) == 2


@pytest.mark.slow
def test_cli_home_scan_writes_table_plots_and_resumes(tmp_path, capsys):
    from neurojax import cli
    argv = ["scan", "--mode", "home", "--grid", "inhibitor.to_selective=-20,-30", "--grid",
            "memory.to_selective=-5,-10", "--trials", "1", "--targets", "usb", "--steps", "12", "--rig", "cpu",
            "--energy-steps", "0", "--chunk", "4", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    table = sweep.read_records(tmp_path)
    assert len(table) == 4 and {"inhibitor.to_selective", "memory.to_selective", "cos_rate"} <= set(table[0])
    assert (tmp_path / "scan_final_selection_rate.png").is_file()
    assert "point" in capsys.readouterr().out
    assert cli.main(argv + ["--resume"]) == 0       # nothing left to run
    assert len(sweep.read_records(tmp_path)) == 4
    for name in ("meta.json", "scan.json"):
        prov = json.loads((tmp_path / name).read_text())["provenance"]
        assert {"git_commit", "config_sha256", "classifier_weights_sha256", "command"} <= set(prov)
        assert set(prov["config_sha256"]) == {"configs/paper.toml", "configs/scene.toml"}


@pytest.mark.slow
def test_robot_scan_tiny(tmp_path):
    """Robot mode plumbing (the setup `neurojax scan` and `neurojax tune` share): 2 points x 1 trial of 5
    control steps on the CPU rig, too short to touch the board."""
    keys, pts = scan.make_points(["inhibitor.to_selective=-20,-30"])
    base = scan.robot_trials_config("native", "cpu", 0.1, sets=["controller.success_radius=0.004"])
    assert (base.backend, base.rig, base.overrides.robot) == ("native", "cpu", ("controller.success_radius=0.004",))
    scan.check_robot_points(base, pts, keys)
    run_chunk = scan.robot_chunk_runner(keys, scan.robot_env_builder(base), [0], ["usb"])
    table = sweep.run_sweep(run_chunk, pts, tmp_path, chunk_size=2, resume=False, key_fields=("point",),
                            progress=False)
    assert len(table) == 2
    assert all(r["trials"] == 1 and r["servo_success_rate"] == 0 for r in table)   # 5 steps cannot reach the board
    assert all(set(scan.ROBOT_METRICS) <= set(r) and set(r["by_target"]) == {"usb"} for r in table)


def test_robot_setup_names_a_bad_set_or_point_before_building(monkeypatch):
    from neurojax.experiments import trials
    monkeypatch.setattr(trials, "build_env", lambda *a, **k: pytest.fail("validation must come first"))
    with pytest.raises(ValueError, match="--set: .*controller.bogus"):
        scan.robot_trials_config("native", "auto", 1.0, sets=["controller.bogus=1"])
    with pytest.raises(ValueError, match="--set: .*camera.bogus"):
        scan.robot_trials_config("native", "auto", 1.0, sets=["camera.bogus=1"])
    base = scan.robot_trials_config("native", "auto", 1.0)
    assert base.rig == "cpu", "auto: the CPU rig on the native backend, as neurojax trials"
    keys, pts = scan.make_points(["inhibitor.to_selective=-20,-1000"])
    with pytest.raises(ValueError, match="scan point 1: .*inhibitor.to_selective"):
        scan.check_robot_points(base, pts, keys)
