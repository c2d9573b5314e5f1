"""`neurojax report` (neurojax/sweeps/report.py): committed summaries equal their records, tables, McNemar."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from neurojax.sweeps import report
from neurojax.sweeps import store as sweep

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
FOLDERS = sorted(str(p.parent.relative_to(RESULTS)) for p in RESULTS.rglob("summary.json")
                 if (p.parent / "records.csv").is_file() and "n_trials" in json.loads(p.read_text()))
HARVESTS = sorted(p.parent for p in RESULTS.rglob("summary.json") if "views_per_socket" in json.loads(p.read_text()))
# Folders written before the outline and 4 mm rules, offset_success_mm and by_target existed: their
# summaries are checked on the keys they have, and their records get the two rules derived.
OLD_FORMAT = {"trials16_sepgate_cpu_full"} | {f"archive/{n}" for n in (
    "trials16_cpu", "trials16_g10_cpu_full", "trials16_r9_cpu_full", "trials16_sepgate_r9_cpu_full", "trials250",
    "trials250_notrack", "trials250_radius9", "trials250_track_run2", "trials64_cpu_full", "trials8_cpu_full")}


@pytest.mark.parametrize("name", FOLDERS)
def test_committed_summary_equals_its_records(name):
    committed = json.loads((RESULTS / name / "summary.json").read_text())
    run = report.load_run(RESULTS / name)
    assert report.summary_differences(committed, run.summary) == []
    assert ("servo_success_rate_outline" not in committed) == (name in OLD_FORMAT)
    assert run.derived_rules == (name in OLD_FORMAT)


@pytest.mark.parametrize("folder", HARVESTS, ids=lambda p: p.name)
def test_committed_harvest_summary_equals_its_parts(folder):
    from neurojax.experiments.classifier import harvest
    committed = json.loads((folder / "summary.json").read_text())
    assert {k: committed[k] for k in ("views", "trials", "views_per_socket")} == harvest.summary(harvest.load([folder]))


def test_old_format_list_names_committed_folders():
    assert OLD_FORMAT <= set(FOLDERS)


def test_summary_differences_finds_a_changed_value():
    a = {"n_trials": 2, "x": {"value": 0.5, "ci95": [math.nan, 1.0], "n": 2}, "meta": {"a": 1}}
    assert report.summary_differences(a, {"n_trials": 2, "x": {"value": 0.5, "ci95": [math.nan, 1.0], "n": 2}}) == []
    diff = report.summary_differences(a, {"n_trials": 2, "x": {"value": 0.5, "ci95": [0.1, 1.0], "n": 2}})
    assert diff == ["x.ci95: [nan, 1.0] -> [0.1, 1.0]"]
    assert report.summary_differences({"y": 1}, {}) == ["y: 1 -> <absent>"]


def test_mcnemar_exact():
    assert report.mcnemar_p(38, 22) == pytest.approx(0.0518, abs=5e-4)
    assert report.mcnemar_p(0, 0) == 1.0 and report.mcnemar_p(3, 3) == 1.0
    assert report.mcnemar_p(0, 6) == pytest.approx(2 / 64)


def _record(trial: int, target: str, success: bool, outline: bool, near: bool) -> dict:
    return {"trial": trial, "seed": 1_000_000 + trial, "target": target, "success": success,
            "success_outline": outline, "success_4mm": near, "contact": True,
            "contact_socket": target if success else "", "contact_x_mm": 25.0, "contact_y_mm": -18.0,
            "offset_mm": 3.0 if near else 9.0, "time_to_contact_s": 20.0, "n_classifications": 4,
            "n_correct": 3, "bad": False, "energy_mj": math.nan}


def _folder(path: Path, records: list[dict]) -> Path:
    path.mkdir()
    sweep.append_records(path / "records.csv", records)
    (path / "meta.json").write_text(json.dumps({"rig": "full", "rig_set": [], "robot_set": [], "robot_config": "None"}))
    return path


def test_report_cli_tables_and_paired_comparison(tmp_path, capsys):
    from neurojax import cli
    a = _folder(tmp_path / "a", [_record(k, "usb", k < 6, k < 3, k < 1) for k in range(8)])
    b = _folder(tmp_path / "b", [_record(k, "usb", k >= 6, k < 3, k < 2) for k in range(8)])
    assert cli.main(["report", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert "75 % [41, 93]" in out and "seeds 1000000..1000007 (evaluation)" in out
    assert "38 % [14, 69]" in out and "12 % [2, 47]" in out       # outline 3 / 8, 4 mm 1 / 8
    assert "provenance: not recorded" in out
    usb = next(line for line in out.splitlines() if line.startswith("usb"))
    assert "6 / 8 (75 %)" in usb and "8.0 mm" in usb              # successes 0..5: offsets 3, 9, 9, 9, 9, 9
    pr = report.paired(report.load_run(a), report.load_run(b))
    assert pr.counts["servo_success_rate"] == {"both": 0, "only_a": 6, "only_b": 2, "neither": 0,
                                               "p": report.mcnemar_p(6, 2)}
    assert pr.counts["servo_success_rate_4mm"]["only_b"] == 1
    assert len(pr.changed) == 8
    assert cli.main(["report", "--markdown", str(a)]) == 0
    assert "| metric | neurojax (95 % CI) | n | paper (sim.) |" in capsys.readouterr().out


def test_report_errors_name_the_folder(tmp_path, capsys):
    from neurojax import cli
    assert cli.main(["report", str(tmp_path)]) == 2
    assert f"{tmp_path}: no records.csv" in capsys.readouterr().err
    other = _folder(tmp_path / "o", [_record(k, "usb", True, True, True) for k in range(2)])
    shifted = _folder(tmp_path / "s", [{**_record(k, "usb", True, True, True), "seed": k} for k in range(2)])
    assert cli.main(["report", str(other), str(shifted)]) == 2
    assert "no common trials" in capsys.readouterr().err


def test_insertion_folders_report_the_insertion_and_its_pushes_against_the_limit():
    """An `--insertion` folder's table adds inserted (beside the real robot's 70 %), time and the pushes
    above `insertion.max_force`, counted from its records; a paired report adds an `inserted` row."""
    run = report.load_run(RESULTS / "insertion_eval250_spiking")
    rows = {r[0]: r for r in report.headline_rows(run)}
    ins = rows["inserted, of the servo successes (paper's rule)"]
    assert ins[2] == str(sum(r["success"] for r in run.records)) and "70%" in ins[3]
    peaks = [r["peak_force_n"] for r in run.records if r["contact"]]
    over = rows["searches pushing above the 10 N limit (largest push)"]
    assert over[1] == f"{sum(p > 10 for p in peaks)} ({max(peaks):.1f} N)" and over[2] == str(len(peaks))
    per_target = [row[-2].split(" / ") for row in report.target_rows(run)]             # "inserted / successes"
    assert sum(int(k) for k, _ in per_target) == sum(r["inserted"] for r in run.records)
    assert sum(int(n) for _, n in per_target) == sum(r["success"] for r in run.records)
    assert all(len(row) == len(report.target_rows(report.load_run(RESULTS / "eval250_mjx"))[0]) + 1
               for row in report.target_rows(run))                                    # the column only here
    old = report.load_run(RESULTS / "archive" / "insertion_eval250_spiking_69403e5")
    c = report.paired(run, old).counts["insertion"]
    assert c["both"] + c["only_a"] == sum(r["inserted"] for r in run.records)
    assert "insertion" not in report.paired(report.load_run(RESULTS / "eval250_mjx"), run).counts
