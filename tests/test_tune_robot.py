"""`neurojax tune --mode robot`: a real tune of short closed-loop trials on the CPU (native backend, CPU rig),
its outputs and a resume that replays without running; the score; seed and option checks before anything runs."""
import json
import math
import re

import pytest

from neurojax import cli
from neurojax.sweeps import scan
from neurojax.sweeps import tune as nt

# one 0.5 s trial per point (too short to reach the board); the 1-step range keeps it to two points,
# which tune seed 3 draws both in generation 0
ROBOT = ["tune", "--mode", "robot", "--space", "inhibitor.to_selective=-21:-20", "--generations", "2",
         "--popsize", "2", "--tune-seed", "3", "--trials", "1", "--targets", "usb", "--time-limit", "0.5",
         "--backend", "native", "--rig", "cpu"]


def _same(a, b) -> bool:
    """Equal scores, NaN equal to NaN."""
    return json.dumps(a) == json.dumps(b)


@pytest.mark.slow
def test_robot_tune_tiny_writes_consistent_outputs_and_resumes(tmp_path, monkeypatch):
    from neurojax.experiments import closed_loop
    from neurojax.paper import load_config
    calls = []
    evaluate = nt.RobotObjective.evaluate
    monkeypatch.setattr(nt.RobotObjective, "evaluate", lambda self, pts: calls.append(len(pts)) or evaluate(self, pts))
    out = tmp_path / "tune"
    argv = ROBOT + ["--heldout-trials", "1", "--heldout-seed", "1000", "--out", str(out)]
    assert cli.main(argv + ["--write-config", str(tmp_path / "w.toml")]) == 0
    # generation 0's two points in one call; every score ties (no trial reaches the board), so the start
    # stays the best and the held-out check runs it once
    assert calls == [2, 1]

    progress = [json.loads(line) for line in (out / "progress.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in progress] == [0, 1] and [r["new"] for r in progress] == [2, 0]
    assert {p["inhibitor.to_selective"] for p in progress[0]["points"]} == {-20, -21}
    for pt, score, row in zip(progress[0]["points"], progress[0]["scores"], progress[0]["rows"]):
        assert row["trials"] == 1 and set(scan.ROBOT_METRICS) <= set(row) and set(row["by_target"]) == {"usb"}
        assert _same(score, list(nt.robot_score(row)))
    scores = [s for r in progress for s in r["scores"]]
    top = max(scores, key=lambda s: nt._rank_key(tuple(s)))

    summary = json.loads((out / "tune.json").read_text())
    assert _same(summary["best_score"], top) and _same(summary["best_score"], progress[-1]["best_score"])
    assert summary["best"] == progress[-1]["best"]
    assert {k: summary["meta"][k] for k in ("mode", "backend", "rig", "time_limit_s")} == {
        "mode": "robot", "backend": "native", "rig": "cpu", "time_limit_s": 0.5}
    assert json.loads((out / "meta.json").read_text())["mode"] == "robot"
    assert summary["best"] == summary["start"] == {"inhibitor.to_selective": -20}
    for name in ("config", "tuned"):
        held = summary["heldout"][name]
        assert held["trials"] == 1 and set(scan.ROBOT_METRICS) <= set(held) and held["hits"] == 0
        assert _same(held["score"], [0.0, math.nan])
    assert summary["heldout"]["seeds"] == [1000]

    text = (out / "tuned.toml").read_text()
    assert "--mode robot" in text and "time limit 0.5 s per trial, backend native, rig cpu" in text
    assert (tmp_path / "w.toml").read_text() == text
    want = load_config(None, [f"{k}={v}" for k, v in summary["best"].items()])
    assert load_config(out / "tuned.toml") == want

    calls.clear()
    monkeypatch.setattr(closed_loop, "run_envs", lambda *a, **k: pytest.fail("a resume must replay, not run"))
    resume = ROBOT + ["--heldout-trials", "0", "--out", str(out), "--resume"]
    assert cli.main(resume) == 0
    assert calls == []
    assert len((out / "progress.jsonl").read_text().splitlines()) == 2
    assert _same(json.loads((out / "tune.json").read_text())["best_score"], top)
    assert len(json.loads((out / "meta.json").read_text())["resumed"]) == 1
    # a resume may stop earlier (or go on longer): the strategy's first generations do not depend on it
    assert cli.main(resume + ["--generations", "1"]) == 0
    assert calls == [] and len((out / "progress.jsonl").read_text().splitlines()) == 2
    assert json.loads((out / "meta.json").read_text())["generations"] == 1
    assert json.loads((out / "tune.json").read_text())["best"] == progress[0]["best"]


def test_robot_score_ranks_both_rules_then_offset_nan_last():
    def row(paper, mm4, offset):
        return {"servo_success_rate": paper, "servo_success_rate_4mm": mm4, "offset_success_mm": offset}

    rows = {"none": row(0.0, 0.0, math.nan), "one rule": row(0.5, 0.0, 2.0), "4mm only": row(0.0, 0.25, math.nan),
            "both far": row(0.5, 0.5, 3.0), "both near": row(0.5, 0.5, 1.0)}
    ranked = sorted(rows, key=lambda k: nt._rank_key(nt.robot_score(rows[k])), reverse=True)
    assert ranked == ["both near", "both far", "one rule", "4mm only", "none"]
    assert nt.robot_score(rows["both near"]) == (1.0, -1.0)


@pytest.mark.parametrize("extra, match", [
    (["--seed", "1000000"], "seed 1,000,000 is an evaluation seed"),
    (["--heldout-seed", "1000000"], "--heldout-seed 1000000 .* evaluation seed"),
    (["--steps", "10"], "--steps is a home-mode option"),
    (["--time-limit", "0"], "--time-limit must be > 0"),
    (["--chunk", "0"], "--chunk must be >= 1"),
    (["--set", "controller.bogus=1"], "controller.bogus"),
    (["--space", "camera.width=40:80"], "camera.width cannot be tuned"),
])
def test_robot_mode_refuses_bad_input_before_building(extra, match, tmp_path, monkeypatch, capsys):
    from neurojax.experiments import trials
    monkeypatch.setattr(trials, "build_env", lambda *a, **k: pytest.fail("refused input must not build an Env"))
    assert cli.main(ROBOT + extra + ["--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("extra, match", [
    (["--seed", "1000000"], "evaluation seed"),
    (["--time-limit", "1"], "--time-limit is a robot-mode option"),
    (["--backend", "native"], "--backend is a robot-mode option"),
    (["--set", "camera.width=40"], "--set camera.width=40: camera/DVS/robot keys need --mode robot"),
])
def test_home_mode_refuses_seeds_and_robot_options(extra, match, tmp_path, capsys):
    argv = ["tune", "--space", "inhibitor.to_selective=-60:-5", "--out", str(tmp_path / "t")]
    assert cli.main(argv + extra) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("backend, chunk, envs_per_call", [
    ("mjx", 4, [(4, 3)]),             # the generation's 3 points in one call, padded to 4 with the last Env
    ("mjx", 2, [(2, 2), (2, 1)]),     # 2 points per call, the last call padded
    ("native", 4, [(3, 3)]),          # native: no padding (the Envs run one after another anyway)
])
def test_robot_objective_runs_a_generation_per_call_padded_on_mjx(backend, chunk, envs_per_call, monkeypatch):
    """The chunking and MJX padding of `RobotObjective` with stand-in Envs and records (no physics)."""
    from types import SimpleNamespace
    from neurojax.experiments import closed_loop
    calls = []

    def run_envs(envs, seeds, targets, **kw):
        calls.append((len(envs), len({id(e) for e in envs})))
        return [e.offset for e in envs]          # the "log" of an Env: its offset

    def record(env, log, i, target, energy=None):
        hit = log < 3
        return {"success": hit, "success_outline": hit, "success_4mm": log < 4, "contact": True, "offset_mm": log,
                "time_to_contact_s": 1.0, "bad": False, "energy_mj": math.nan, "n_correct": 1,
                "n_classifications": 1, "visited": [target]}

    def build(overrides):
        return SimpleNamespace(arm=SimpleNamespace(spec=SimpleNamespace(backend=backend)),
                               offset=float(overrides[0].split("=")[1]))

    monkeypatch.setattr(closed_loop, "run_envs", run_envs)
    monkeypatch.setattr(closed_loop, "record", record)
    obj = nt.RobotObjective(["x"], build, [0, 1], ["usb"], chunk=chunk)
    scores = obj([{"x": 2.0}, {"x": 3.5}, {"x": 5.0}])
    assert calls == envs_per_call
    assert _same(scores, [[2.0, -2.0], [1.0, math.nan], [0.0, math.nan]])
    assert obj.timing.point_trials == 3 * 2 and set(obj.rows) == {(2.0,), (3.5,), (5.0,)}
