"""Seed discipline (neurojax/experiments/seeds.py): scans and tuning refuse evaluation seeds before any work."""
from __future__ import annotations

import pytest

from neurojax.experiments import seeds


def test_ranges():
    seeds.check_development_seeds([0, 1, 999_999], "test")
    assert seeds.is_evaluation(1_000_000) and not seeds.is_development(1_000_000)
    assert seeds.is_development(999_999) and not seeds.is_evaluation(999_999)
    assert seeds.seed_set([0, 5]) == "development"
    assert seeds.seed_set([1_000_000, 1_000_249]) == "evaluation"
    assert seeds.seed_set([999_999, 1_000_000]) == "mixed"


@pytest.mark.parametrize("bad", [[1_000_000], [999_998, 999_999, 1_000_000], [-1]])
def test_refusal_is_one_line_naming_both_ranges(bad):
    with pytest.raises(ValueError) as err:
        seeds.check_development_seeds(bad, "neurojax scan --seed")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("neurojax scan --seed: seed ")
    assert "0 <= seed < 1,000,000" in msg and ">= 1,000,000" in msg


@pytest.mark.parametrize("argv, flag", [
    (["scan", "--grid", "inhibitor.to_selective=-10,-20", "--seed", "1000000"], "--seed 1000000"),
    (["scan", "--grid", "inhibitor.to_selective=-10,-20", "--seed", "999999", "--trials", "2"], "--trials 2"),
    (["scan", "--mode", "robot", "--grid", "tracking.radius=7", "--seed", "1000003"], "--seed 1000003"),
    (["tune", "--space", "inhibitor.to_selective=-60:-5", "--seed", "1000000"], "--seed 1000000"),
    (["tune", "--space", "inhibitor.to_selective=-60:-5", "--heldout-seed", "999999", "--heldout-trials", "2"],
     "--heldout-seed 999999"),
])
def test_scan_and_tune_refuse_evaluation_seeds_before_any_work(argv, flag, tmp_path, capsys):
    from neurojax import cli
    out = tmp_path / "out"
    assert cli.main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err and "evaluation seed" in err and "1,000,000" in err
    assert not out.exists(), "nothing may be written before the seeds are checked"
