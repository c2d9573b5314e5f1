"""neurojax.sweeps.tune: the evolution strategy on toy objectives, determinism, bounds, the tuned TOML."""
import math

import pytest

from neurojax.sweeps import tune as nt

SPACE = [nt.Param("a", -60, -5, True), nt.Param("b", 1, 8, True), nt.Param("c", -255, -60, True)]
OPT = {"a": -37, "b": 3, "c": -101}


def quadratic(points):
    """A concave quadratic with its integer maximum at OPT (value 0)."""
    return [-((p["a"] - OPT["a"]) ** 2 + 10 * (p["b"] - OPT["b"]) ** 2 + 0.1 * (p["c"] - OPT["c"]) ** 2)
            for p in points]


def test_finds_integer_optimum_within_bounds():
    seen = []

    def obj(points):
        seen.extend(points)
        return quadratic(points)

    res = nt.tune(obj, SPACE, generations=40, popsize=12, seed=0)
    assert res.best == OPT and res.best_score == 0.0
    for p in seen:
        for s in SPACE:
            assert isinstance(p[s.key], int) and s.lo <= p[s.key] <= s.hi
    assert len(seen) == len({tuple(p.values()) for p in seen}) == res.evaluations   # memoised


def test_optimum_on_the_bound_and_float_keys():
    space = [nt.Param("x", 0, 10, True), nt.Param("y", -1.0, 1.0, False)]
    res = nt.tune(lambda ps: [p["x"] - (p["y"] - 0.25) ** 2 for p in ps], space, 30, 10, seed=3)
    assert res.best["x"] == 10 and abs(res.best["y"] - 0.25) < 0.05
    for rec in res.history:
        for p in rec["points"]:
            assert 0 <= p["x"] <= 10 and -1.0 <= p["y"] <= 1.0 and isinstance(p["y"], float)


def test_deterministic_given_seed_and_resume_replays():
    a = nt.tune(quadratic, SPACE, 6, 8, seed=7)
    b = nt.tune(quadratic, SPACE, 6, 8, seed=7)
    c = nt.tune(quadratic, SPACE, 6, 8, seed=8)
    assert a.history == b.history and a.best == b.best
    assert a.history != c.history
    # resume: the recorded evaluations replay without calling the objective, then it continues
    calls = []
    d = nt.tune(lambda ps: calls.append(len(ps)) or quadratic(ps), SPACE, 6, 8, seed=7, memo=a.memo)
    def strip(h):
        return [{k: v for k, v in r.items() if k != "new"} for r in h]

    assert calls == [] and strip(d.history) == strip(a.history) and d.evaluations == 0
    e = nt.tune(quadratic, SPACE, 9, 8, seed=7, memo=a.memo)
    assert strip(e.history[:6]) == strip(a.history) and e.evaluations > 0


def test_tuple_scores_tie_break_and_init():
    space = [nt.Param("w", 0, 20, True)]
    # first element is flat above 10: the second (fewer "spikes") decides
    res = nt.tune(lambda ps: [(float(p["w"] >= 10), -p["w"]) for p in ps], space, 15, 6, seed=1,
                  init={"w": 20})
    assert res.history[0]["points"][0] == {"w": 20}   # generation 0 evaluates the start point
    assert res.best == {"w": 10} and res.best_score == (1.0, -10.0)
    # NaN ranks last
    res = nt.tune(lambda ps: [math.nan if p["w"] > 5 else p["w"] for p in ps], space, 10, 6, seed=1)
    assert res.best == {"w": 5}


def test_argument_errors():
    with pytest.raises(ValueError, match="popsize"):
        nt.tune(quadratic, SPACE, 3, 1, seed=0)
    with pytest.raises(ValueError, match="tuned twice"):
        nt.parse_space(["a=1:2", "a=3:4"])
    assert nt.parse_space(["inhibitor.to_selective=-60:-5", "x=0:1.5"]) == [
        nt.Param("inhibitor.to_selective", -60, -5, True), nt.Param("x", 0, 1.5, False)]
    with pytest.raises(ValueError, match="selective.bogus"):
        nt.check_space(nt.parse_space(["selective.bogus=1:2"]))
    with pytest.raises(ValueError, match="inhibitor.to_selective"):
        nt.check_space(nt.parse_space(["inhibitor.to_selective=-300:-5"]))   # outside the weight range
    with pytest.raises(ValueError, match="cannot be tuned"):
        nt.check_space(nt.parse_space(["run.seed=0:3"]))


def test_write_tuned_config(tmp_path):
    from neurojax.paper import load_config
    radius = nt.config_values(nt.parse_space(["relational.gate_radius=0:12"]))["relational.gate_radius"]
    best = {"inhibitor.to_selective": -35, "classifier.readout.neuron.vth": 14,
            "relational.gate_radius": radius, "nsm.cod_to_selective": -90}
    path = nt.write_tuned_config(best, tmp_path / "tuned.toml", header="# test")
    text = path.read_text()
    assert text.startswith("# test\nextends = \"paper.toml\"\n")
    assert "[inhibitor]\nto_selective = -35  # tuned: was -20" in text
    assert "[classifier.readout.neuron]\nvth = 14  # tuned: was 10" in text
    assert "[nsm]\ncod_to_selective = -90  # tuned: was -120" in text
    assert text.count("tuned: was") == 3 and "gate_radius" not in text   # kept its value: not listed
    cfg = load_config(path)
    assert cfg == load_config(None, [f"{k}={v}" for k, v in best.items()])
    assert nt.config_values(nt.parse_space(["inhibitor.to_selective=-60:-5"])) == {"inhibitor.to_selective": -20}


def test_shipped_tuned_config_extends_paper_and_lists_only_its_changes():
    from neurojax.engine import config as nconfig
    from neurojax.paper import load_config
    text = (nconfig.config_dir() / "tuned.toml").read_text()
    assert 'extends = "paper.toml"' in text
    tuned = load_config(nconfig.config_dir() / "tuned.toml")
    changes = [line.split("=")[0].strip() for line in text.splitlines() if "# tuned: was" in line]
    assert len(changes) == 4
    assert tuned != load_config(None) and tuned.tracking == load_config(None).tracking   # the rest is paper.toml's


def test_extends_cycle_and_missing_base_are_named(tmp_path):
    from neurojax.engine import config as nconfig
    from neurojax.paper import load_config
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(nconfig.ConfigError, match="cycle"):
        load_config(tmp_path / "a.toml")
    (tmp_path / "c.toml").write_text('extends = "nowhere.toml"\n')
    with pytest.raises(FileNotFoundError, match="nowhere.toml"):
        load_config(tmp_path / "c.toml")


def test_cli_validates_before_running(tmp_path, capsys):
    from neurojax import cli
    out = str(tmp_path / "t")
    assert cli.main(["tune", "--space", "selective.bogus=1:2", "--out", out]) == 2
    assert "selective.bogus" in capsys.readouterr().err
    assert cli.main(["tune", "--space", "inhibitor.to_selective=-60:-30", "--out", out]) == 2
    assert "excludes the config's value -20" in capsys.readouterr().err
    assert cli.main(["tune", "--space", "inhibitor.to_selective=-60:-5", "--trials", "4",
                     "--heldout-seed", "2", "--out", out]) == 2
    assert "overlap" in capsys.readouterr().err
