"""Sweep machinery: resume after interruption, overwrite/meta refusals, CSV round trip, stats, plots."""
from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from neurojax.experiments import record_plots as plots_sweep
from neurojax.sweeps import store as sweep
from neurojax.experiments import stats

KEY = ("trial",)
TARGETS = ("usb", "ethernet", "hdmi", "displayport")


def _items(n: int = 10) -> list[dict]:
    return [{"trial": k, "seed": 100 + k, "target": TARGETS[k % 4]} for k in range(n)]


def _result(item: dict) -> dict:
    """A deterministic fake trial result of every stored type."""
    k = item["trial"]
    return {"success": k % 3 != 0, "offset_mm": math.nan if k % 5 == 4 else 0.25 * k,
            "contact_mm": [float(k), -float(k) / 2], "steps": np.int32(10 * k),
            "time_to_contact_s": np.float32(0.5 + k / 8)}


def _run_chunk(calls: list | None = None, fail_on: int | None = None):
    """A run_chunk that logs its chunks and raises on the `fail_on`-th call (1-based)."""
    calls = [] if calls is None else calls

    def run(chunk: list[dict]) -> list[dict]:
        calls.append([it["trial"] for it in chunk])
        if fail_on is not None and len(calls) == fail_on:
            raise RuntimeError("simulated crash")
        return [_result(it) for it in chunk]
    return run


def _sweep(out, run, resume=False, meta=None, items=None, chunk_size=3):
    return sweep.run_sweep(run, items or _items(), out, chunk_size, resume, KEY, progress=False,
                           meta=meta or {"config": "robot.toml", "overrides": ["sim.trials=10"]})


def _same(a: list[dict], b: list[dict]) -> bool:
    """Record lists equal, NaN == NaN."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_resume_after_interruption_matches_uninterrupted(tmp_path):
    calls: list = []
    with pytest.raises(RuntimeError, match="simulated crash"):
        _sweep(tmp_path / "a", _run_chunk(calls, fail_on=3))
    assert calls == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    on_disk = sweep.read_records(tmp_path / "a")
    assert [r["trial"] for r in on_disk] == [0, 1, 2, 3, 4, 5]

    calls.clear()
    resumed = _sweep(tmp_path / "a", _run_chunk(calls), resume=True)
    assert calls == [[6, 7, 8], [9]]
    full = _sweep(tmp_path / "b", _run_chunk())
    assert _same(resumed, full)
    assert [r["trial"] for r in resumed] == list(range(10))
    assert _same(sweep.read_records(tmp_path / "a" / sweep.RECORDS), full)

    calls.clear()
    again = _sweep(tmp_path / "a", _run_chunk(calls), resume=True)
    assert calls == [] and _same(again, full)


def test_parallel_chunks_are_appended_in_item_order(tmp_path):
    """On an executor the chunks run at once and finish in any order; records.csv is the serial run's."""
    import threading
    from concurrent.futures import ThreadPoolExecutor
    first_may_finish = threading.Event()

    def run(chunk):
        if chunk[0]["trial"] == 0:
            assert first_may_finish.wait(10)   # chunk 0 ends only once a later chunk has ended
        else:
            first_may_finish.set()
        return [_result(it) for it in chunk]

    serial = _sweep(tmp_path / "serial", _run_chunk())
    with ThreadPoolExecutor(2) as pool:
        parallel = sweep.run_sweep(run, _items(), tmp_path / "parallel", 3, False, KEY, progress=False,
                                   meta={"config": "robot.toml", "overrides": ["sim.trials=10"]}, executor=pool)
    assert _same(parallel, serial)
    assert (tmp_path / "parallel" / "records.csv").read_bytes() == (tmp_path / "serial" / "records.csv").read_bytes()


def test_a_failing_parallel_chunk_keeps_the_chunks_before_it(tmp_path):
    """The second chunk fails: the first is on disk, the later ones (finished or not) are not written."""
    from concurrent.futures import ThreadPoolExecutor

    def run(chunk):
        if chunk[0]["trial"] == 3:
            raise RuntimeError("simulated crash")
        return [_result(it) for it in chunk]

    with ThreadPoolExecutor(2) as pool, pytest.raises(RuntimeError, match="simulated crash"):
        sweep.run_sweep(run, _items(), tmp_path / "a", 3, False, KEY, progress=False, executor=pool)
    assert [r["trial"] for r in sweep.read_records(tmp_path / "a")] == [0, 1, 2]


def test_resume_with_other_chunk_size_and_partial_tail(tmp_path):
    out = tmp_path / "s"
    with pytest.raises(RuntimeError):
        _sweep(out, _run_chunk(fail_on=2))
    with (out / sweep.RECORDS).open("a") as f:
        f.write("3,103,usb,tr")  # a write cut short by a kill
    resumed = _sweep(out, _run_chunk(), resume=True, chunk_size=4)
    assert _same(resumed, _sweep(tmp_path / "full", _run_chunk()))


def test_refuses_to_overwrite_without_resume(tmp_path):
    _sweep(tmp_path, _run_chunk())
    before = (tmp_path / sweep.RECORDS).read_bytes()
    with pytest.raises(sweep.SweepError, match="--resume"):
        _sweep(tmp_path, _run_chunk())
    assert (tmp_path / sweep.RECORDS).read_bytes() == before


def test_meta_mismatch_names_the_field(tmp_path):
    with pytest.raises(RuntimeError):
        _sweep(tmp_path, _run_chunk(fail_on=2))
    with pytest.raises(sweep.SweepError, match="overrides"):
        _sweep(tmp_path, _run_chunk(), resume=True, meta={"config": "robot.toml", "overrides": []})
    with pytest.raises(sweep.SweepError, match="n_items: 10 -> 12"):
        _sweep(tmp_path, _run_chunk(), resume=True, items=_items(12))
    meta = json.loads((tmp_path / sweep.META).read_text())
    assert meta["n_items"] == 10 and meta["key_fields"] == ["trial"]


def test_bad_items_and_records_are_refused(tmp_path):
    dup = _items(3) + [{"trial": 1, "seed": 0, "target": "usb"}]
    with pytest.raises(sweep.SweepError, match="share the key"):
        _sweep(tmp_path / "d", _run_chunk(), items=dup)
    with pytest.raises(sweep.SweepError, match="2 records for a chunk of 3"):
        _sweep(tmp_path / "n", lambda chunk: [_result(it) for it in chunk[:2]])
    assert sweep.read_records_count(tmp_path / "n" / sweep.RECORDS) == 0


def test_csv_round_trip(tmp_path):
    recs = [{"trial": 0, "name": "usb", "ok": True, "x": 0.1, "nan": math.nan, "inf": math.inf,
             "xy": (1.5, -2.0), "nested": [[1, 2], [3]], "arr": np.arange(3, dtype=np.float32),
             "none": None, "word": "nan", "d": {"a": 1}},
            {"trial": 1, "name": "hdmi", "ok": False, "x": 1e-300, "nan": 2.0, "inf": -math.inf,
             "xy": [math.nan, 3.0], "nested": [], "arr": np.zeros(0), "none": None, "word": "usb",
             "d": {}}]
    path = tmp_path / sweep.RECORDS
    sweep.append_records(path, recs[:1])
    sweep.append_records(path, recs[1:])
    got = sweep.read_records(path)
    assert list(got[0]) == list(recs[0])
    assert got[0]["ok"] is True and got[1]["ok"] is False
    assert got[0]["x"] == 0.1 and got[1]["x"] == 1e-300
    assert math.isnan(got[0]["nan"]) and got[1]["nan"] == 2.0
    assert got[0]["inf"] == math.inf and got[1]["inf"] == -math.inf
    assert got[0]["xy"] == [1.5, -2.0] and math.isnan(got[1]["xy"][0]) and got[1]["xy"][1] == 3.0
    assert got[0]["nested"] == [[1, 2], [3]] and got[1]["nested"] == []
    assert got[0]["arr"] == [0.0, 1.0, 2.0] and got[1]["arr"] == []
    assert got[0]["none"] is None
    assert got[0]["word"] == "nan" and got[1]["word"] == "usb"
    assert got[0]["d"] == {"a": 1} and isinstance(got[0]["trial"], int)
    assert path.read_text().count("trial") == 1
    with pytest.raises(sweep.SweepError, match="extra fields"):
        sweep.append_records(path, [{**recs[0], "more": 1}])


def test_progress_without_tty_prints_a_line_per_chunk(tmp_path):
    stream = io.StringIO()
    sweep.run_sweep(_run_chunk(), _items(7), tmp_path, 3, False, KEY, stream=stream)
    lines = stream.getvalue().splitlines()
    assert [ln.split()[0] for ln in lines] == ["0/7", "3/7", "6/7", "7/7"]
    assert "trials/s" in lines[-1] and "ETA" in lines[-1] and "\r" not in stream.getvalue()


def test_wilson_known_values():
    lo, hi = stats.wilson_ci(68, 100)
    assert lo == pytest.approx(0.5834, abs=5e-4) and hi == pytest.approx(0.7633, abs=5e-4)
    lo, hi = stats.wilson_ci(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=5e-4)
    assert stats.wilson_ci(10, 10)[1] == 1.0
    assert all(math.isnan(v) for v in stats.wilson_ci(0, 0))
    with pytest.raises(ValueError):
        stats.wilson_ci(5, 4)


def test_mean_ci():
    e = stats.mean_ci([1.0, 2.0, 3.0, None, math.nan])
    assert e.n == 3 and e.value == 2.0
    assert e.hi - e.value == pytest.approx(4.302653 / math.sqrt(3))  # t_{0.975, 2} * s / sqrt(n)
    b1, b2 = stats.mean_ci(range(20), method="bootstrap"), stats.mean_ci(range(20), method="bootstrap")
    assert b1 == b2 and b1.lo < 9.5 < b1.hi
    one = stats.mean_ci([4.0])
    assert one.n == 1 and one.value == 4.0 and math.isnan(one.lo)
    assert stats.mean_ci([]).n == 0


def test_summarize_toy_table():
    recs = [{"target": t, "success": s, "offset_mm": o}
            for t, s, o in [("usb", True, 1.0), ("usb", False, math.nan), ("hdmi", True, 2.0),
                            ("hdmi", True, 3.0), ("usb", True, None)]]
    spec = {"success_rate": ("rate", "success"), "offset_mm": "offset_mm",
            "offset_ok": stats.Metric("offset_mm", "median", where="success")}
    s = stats.summarize(recs, spec)
    assert s["success_rate"]["value"] == 0.8 and s["success_rate"]["n"] == 5
    assert s["success_rate"]["ci95"] == pytest.approx(list(stats.wilson_ci(4, 5, 1.959964)))
    assert s["offset_mm"]["value"] == 2.0 and s["offset_mm"]["n"] == 3
    assert s["offset_ok"]["value"] == 2.0 and s["offset_ok"]["n"] == 3
    by = stats.summarize(recs, spec, by="target")
    assert list(by) == ["hdmi", "usb"]
    assert by["usb"]["success_rate"]["n"] == 3 and by["hdmi"]["offset_mm"]["value"] == 2.5
    with pytest.raises(ValueError, match="allowed"):
        stats.Metric("x", "mode")


def _png(path) -> bool:
    """The file decodes as an image of a real figure: not tiny, not blank, more than a couple of colours drawn."""
    from matplotlib import image
    px = image.imread(path)[..., :3]
    drawn = (px < 0.95).any(axis=-1).mean()
    colours = len(np.unique((px.reshape(-1, 3) * 255).astype(np.uint8), axis=0))
    return px.shape[0] >= 150 and px.shape[1] >= 200 and drawn > 0.02 and colours >= 8


def test_plots_write_png(tmp_path):
    recs = _sweep(tmp_path / "sweep", _run_chunk(), items=_items(40), chunk_size=16)
    outlines = np.array([[[0, 0], [10, 0], [10, 5], [0, 5]], [[-10, -8], [-2, -8], [-2, 0], [-10, 0]]])
    paths = [plots_sweep.contact_scatter(recs, outlines, tmp_path / "c.png", xy="contact_mm",
                                         labels=["a", "b"]),
             plots_sweep.success_by_target(recs, tmp_path / "s.png"),
             plots_sweep.histograms(recs, ["offset_mm", "time_to_contact_s"], tmp_path / "h.png",
                                    by="success")]
    table = [{"vth": v, "du": d, "seed": s, "rate": 0.1 * v + 0.001 * d + 0.01 * s}
             for v in (1, 2, 4) for d in (100, 300) for s in range(2)]
    paths += [plots_sweep.heatmap(table, "vth", "du", "rate", tmp_path / "m.png"),
              plots_sweep.lines(table, "vth", "rate", "du", tmp_path / "l.png")]
    assert all(_png(p) for p in paths)


def test_contact_scatter_with_real_socket_outlines(tmp_path):
    from robot import camera, socketboard
    rig = camera.load_rig()
    outlines_mm = socketboard.socket_outlines(rig.scene) * 1e3  # world frame, metres -> mm
    centres_mm = socketboard.socket_centres(rig.scene) * 1e3
    assert outlines_mm.shape == (len(socketboard.SOCKETS), 4, 2)
    assert np.allclose(outlines_mm.mean(1), centres_mm, atol=1.0)
    recs = [{"success": k % 2 == 0, "contact_x_mm": float(c[0]) + k * 0.3, "contact_y_mm": float(c[1])}
            for k, c in enumerate(np.repeat(centres_mm, 3, axis=0))]
    path = plots_sweep.contact_scatter(recs, outlines_mm, tmp_path / "board.png", labels=socketboard.SOCKETS)
    assert _png(path)


def test_success_zones_agree_with_the_success_rule(tmp_path):
    """The dashed zones of contacts.png bound exactly the tips `controller.socket_under` counts."""
    import types
    from neurojax.experiments.trials import success_zones
    from robot import controller
    rects = np.array([[-0.03, -0.02, 0.012, 0.0045], [0.03, -0.02, 0.016, 0.013],
                      [-0.03, 0.02, 0.014, 0.0045], [0.03, 0.02, 0.016, 0.0048]])
    arm = types.SimpleNamespace(socket_rects=rects, spec=types.SimpleNamespace(rim=0.001, plug_half_xy=(0.006, 0.004)))
    zones = success_zones(arm)
    for i, z in enumerate(zones):
        lo, hi = z.min(0) / 1e3, z.max(0) / 1e3
        for tip, want in ((lo + 1e-5, i), (hi - 1e-5, i), (lo - 1e-4, -1), (hi + 1e-4, -1)):
            assert int(controller.socket_under(rects, tip, np.array(arm.spec.plug_half_xy), arm.spec.rim)) == want
    recs = [{"success": True, "contact_x_mm": -30.0, "contact_y_mm": -20.0}]
    assert _png(plots_sweep.contact_scatter(recs, zones, tmp_path / "z.png", zones=zones))


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_on_a_tty_redraws_one_line(tmp_path):
    stream = _Tty()
    sweep.run_sweep(_run_chunk(), _items(7), tmp_path, 3, False, KEY, stream=stream)
    text = stream.getvalue()
    assert text.count("\r") == 4 and text.endswith("\n") and text.count("\n") == 1


def test_resume_with_nothing_to_resume_says_so(tmp_path):
    with pytest.raises(sweep.SweepError, match="holds no sweep to resume"):
        _sweep(tmp_path / "empty", _run_chunk(), resume=True)
    assert not (tmp_path / "empty" / sweep.META).exists()


def test_interrupt_says_how_much_is_recorded_and_reraises(tmp_path):
    def run(chunk):
        if chunk[0]["trial"] >= 6:
            raise KeyboardInterrupt
        return [_result(it) for it in chunk]

    with pytest.raises(KeyboardInterrupt) as err:
        sweep.run_sweep(run, _items(), tmp_path, 3, False, KEY, progress=False)
    assert str(err.value) == f"interrupted: 6 of 10 recorded in {tmp_path}; rerun with --resume"


def test_cli_prints_the_interrupt_line_and_exits_130(tmp_path, monkeypatch, capsys):
    from neurojax import cli
    from neurojax.cli import report

    def interrupted(args):
        sweep.run_sweep(lambda chunk: (_ for _ in ()).throw(KeyboardInterrupt), _items(2), tmp_path, 1, False, KEY,
                        progress=False)

    monkeypatch.setattr(report, "main", interrupted)
    assert cli.main(["report", "somewhere"]) == 130
    assert capsys.readouterr().err.strip() == (f"neurojax report: interrupted: 0 of 2 recorded in {tmp_path}; "
                                               "rerun with --resume")


def test_contact_scatter_draws_circles(tmp_path):
    recs = [{"success": True, "contact_x_mm": 1.0, "contact_y_mm": 0.5}]
    square = [[[-5, -5], [5, -5], [5, 5], [-5, 5]]]
    path = plots_sweep.contact_scatter(recs, square, tmp_path / "c.png", zones=square, zone_label="perimeter",
                                       outline_label="outline", circles=[[0.0, 0.0, 4.0]], circle_label="4 mm")
    assert _png(path)


def test_records_read_as_a_dataframe_and_written_as_parquet(tmp_path):
    """Records as a pandas DataFrame keep the CSV's columns and decoded types; Parquet reads back the same
    values (list cells as JSON text)."""
    import json

    import pandas as pd

    recs = [{"trial": 0, "target": "usb", "success": True, "offset_mm": 2.5, "visited": ["usb", "hdmi"]},
            {"trial": 1, "target": "hdmi", "success": False, "offset_mm": None, "visited": []}]
    sweep.append_records(tmp_path / sweep.RECORDS, recs)
    frame = sweep.records_frame(tmp_path)
    assert list(frame.columns) == ["trial", "target", "success", "offset_mm", "visited"]
    assert frame["trial"].tolist() == [0, 1] and frame["success"].tolist() == [True, False]
    assert frame["offset_mm"].iloc[0] == 2.5 and pd.isna(frame["offset_mm"].iloc[1])
    assert frame["visited"].tolist() == [["usb", "hdmi"], []]
    back = pd.read_parquet(sweep.write_parquet(tmp_path))
    assert (tmp_path / "records.parquet").is_file() and back["target"].tolist() == ["usb", "hdmi"]
    assert [json.loads(v) for v in back["visited"]] == [["usb", "hdmi"], []]
    assert back["success"].tolist() == [True, False] and back["trial"].tolist() == [0, 1]
