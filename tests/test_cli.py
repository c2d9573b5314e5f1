"""The command line as a daily user meets it (issue 17): progress, interrupts, output checks, flags,
the printed timeline and the summaries' intervals. The slow work is replaced by fakes, so each test
runs in about a second and checks what the command line itself does."""
import argparse
import io
import math
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from neurojax import cli
from neurojax.experiments.progress import Progress
from neurojax.experiments import home_pose as home
from neurojax.experiments import stats

README = Path(__file__).parents[1] / "README.md"


def _fake_run(calls=None):
    """A stand-in for home_pose.run_and_report: reports three chunks of progress, writes nothing."""
    def run_and_report(cfg, out, on_step=None):
        if calls is not None:
            calls.append(out)
        for done in (10, 20, cfg.run.steps):
            on_step(done)
        return {"text": "timeline"}
    return run_and_report


def _never_run(*args, **kwargs):
    raise AssertionError("the command did work before checking its output path")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli._parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


# 1. Long commands print nothing; Ctrl-C or SIGTERM gives a traceback.

def test_progress_lines_off_a_terminal_have_rate_and_eta():
    stream = io.StringIO()
    with Progress(30, "steps", "run", stream=stream, every_s=0) as bar:
        for _ in range(3):
            bar.update(10)
    lines = stream.getvalue().splitlines()
    assert [ln.split(" ")[1] for ln in lines] == ["0/30", "10/30", "20/30", "30/30"]
    assert all("steps/s" in ln and "ETA" in ln for ln in lines)
    assert "? steps/s" in lines[1] and re.search(r"\| [0-9.e+]+ steps/s", lines[2]) and "\r" not in stream.getvalue()


def test_progress_on_a_terminal_redraws_one_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True
    stream = Tty()
    with Progress(3, "scenes", "eval", stream=stream, redraw_s=0) as bar:
        bar.print("a log line")
        for _ in range(3):
            bar.update()
    text = stream.getvalue()
    assert text.endswith("\n") and "a log line\n" in text and text.count("\r") >= 4


def test_run_shows_progress_on_stderr(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(home, "run_and_report", _fake_run())
    assert cli.main(["run", "--steps", "30", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("run: 0/30 steps") and err[-1].startswith("run: 30/30 steps (100%)")
    assert all("ETA" in ln for ln in err)


def _fake_classifier(monkeypatch, make_test_data=None):
    """eval-classifier's data and networks replaced: 8 empty samples, every one classified usb."""
    from neurojax.experiments.classifier import train
    from neurojax.paper.classifier import deploy

    def test_data(cfg, on_chunk=None):
        for _ in range(2):
            on_chunk(1)
        return np.zeros((8, cfg.data.bins, 40, 40), bool), np.arange(8) % 4

    counts = lambda xs: np.tile([3, 1, 0, 0], (len(xs), 1))  # noqa: E731
    monkeypatch.setattr(train, "make_test_data", make_test_data or test_data)
    monkeypatch.setattr(deploy, "classify_batch", lambda xs, path, batch: (np.zeros(len(xs), int), counts(xs)))
    monkeypatch.setattr(train, "predict_float", lambda cfg, params, xs: counts(xs))


def test_eval_classifier_shows_progress_of_each_stage(tmp_path, monkeypatch, capsys):
    _fake_classifier(monkeypatch)
    assert cli.main(["eval-classifier", "--out", str(tmp_path), "--n-test", "8"]) == 0
    out, err = capsys.readouterr()
    for stage in ("sensing: 2/2 scenes", "fixed-point network: 8/8 samples", "float network: 8/8 samples"):
        assert f"eval-classifier: {stage} (100%)" in err
    assert out.strip().splitlines()[-1] == f"outputs in {tmp_path}: summary.json, confusion.png"


def test_ctrl_c_ends_with_one_line_and_exit_130(tmp_path, monkeypatch, capsys):
    def interrupted(cfg, on_chunk=None):
        raise KeyboardInterrupt
    _fake_classifier(monkeypatch, make_test_data=interrupted)
    assert cli.main(["eval-classifier", "--out", str(tmp_path), "--n-test", "8"]) == 130
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == "neurojax eval-classifier: interrupted" and not any("Traceback" in ln for ln in err)


def test_sigterm_interrupts_as_ctrl_c_does(tmp_path, monkeypatch, capsys):
    def terminated(cfg, out, on_step=None):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(10)
    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(home, "run_and_report", terminated)
    t0 = time.monotonic()
    assert cli.main(["run", "--steps", "5", "--out", str(tmp_path / "o")]) == 130
    assert time.monotonic() - t0 < 5 and signal.getsignal(signal.SIGTERM) is before
    assert capsys.readouterr().err.splitlines()[-1] == "neurojax run: interrupted"


def test_an_interrupt_message_of_the_command_is_shown(tmp_path, monkeypatch, capsys):
    def stopped(cfg, out, on_step=None):
        raise KeyboardInterrupt("interrupted: 3 of 8 recorded in DIR; rerun with --resume")
    monkeypatch.setattr(home, "run_and_report", stopped)
    assert cli.main(["run", "--steps", "5", "--out", str(tmp_path / "o")]) == 130
    assert capsys.readouterr().err.splitlines()[-1] == \
        "neurojax run: interrupted: 3 of 8 recorded in DIR; rerun with --resume"


# 2. Output paths are checked only after the work; file-system errors end in a traceback.

@pytest.mark.parametrize("command", [
    ["run", "--steps", "5"], ["camera"], ["reproduce", "--seeds", "1"], ["eval-classifier"], ["loihi", "--demo"]])
def test_an_output_path_that_is_a_file_is_refused_before_any_work(tmp_path, monkeypatch, capsys, command):
    from neurojax.experiments import reproduce
    monkeypatch.setattr(home, "run_and_report", _never_run)
    monkeypatch.setattr(reproduce, "run", _never_run)
    _fake_classifier(monkeypatch, make_test_data=_never_run)
    out = tmp_path / "taken"
    out.write_text("x")
    assert cli.main(command + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"--out {out} is a file; give a folder")


def test_an_unwritable_output_folder_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    import neurojax.cli.paths
    monkeypatch.setattr(home, "run_and_report", _never_run)
    monkeypatch.setattr(neurojax.cli.paths.os, "access", lambda path, mode: Path(path) != tmp_path)
    assert cli.main(["run", "--steps", "5", "--out", str(tmp_path / "new" / "run")]) == 2
    assert capsys.readouterr().err.strip() == f"neurojax run: error: --out {tmp_path / 'new' / 'run'}: {tmp_path} is not writable"


def test_earlier_outputs_are_replaced_only_with_overwrite(tmp_path, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(home, "run_and_report", _fake_run(calls))
    (tmp_path / "summary.json").write_text("{}")
    assert cli.main(["run", "--steps", "30", "--out", str(tmp_path)]) == 2 and not calls
    assert "already holds summary.json; pass --overwrite" in capsys.readouterr().err
    assert cli.main(["run", "--steps", "30", "--out", str(tmp_path), "--overwrite"]) == 0 and calls


def test_train_classifier_refuses_an_existing_weights_file_before_sensing(tmp_path, monkeypatch, capsys):
    from neurojax.experiments.classifier import train
    monkeypatch.setattr(train, "make_train_data", _never_run)
    weights = tmp_path / "w.npz"
    weights.write_bytes(b"weights")
    assert cli.main(["train-classifier", "--out", str(weights)]) == 2
    assert "already exists; pass --overwrite" in capsys.readouterr().err


def test_a_file_system_error_is_one_line(tmp_path, monkeypatch, capsys):
    def denied(cfg, out, on_step=None):
        raise PermissionError(13, "Permission denied", str(tmp_path / "o" / "raster.png"))
    monkeypatch.setattr(home, "run_and_report", denied)
    assert cli.main(["run", "--steps", "5", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"neurojax run: error: Permission denied: {tmp_path / 'o' / 'raster.png'}"
    assert not any("Traceback" in ln or "Errno" in ln for ln in err)


# 4. No defaults in --help, flags without help, --set unlike across commands, commands missing in README.

def test_every_flag_has_help_and_help_shows_defaults():
    parsers = _subparsers()
    missing = [(name, a.option_strings or a.dest) for name, p in parsers.items() for a in p._actions if not a.help]
    assert not missing
    assert "(default: runs/home)" in parsers["run"].format_help()
    assert "(default: 50)" in parsers["reproduce"].format_help()
    assert "(default: 5)" in parsers["camera"].format_help()


@pytest.mark.parametrize("command", ["run", "camera", "reproduce", "train-classifier", "eval-classifier", "loihi"])
def test_set_takes_several_values_and_repeats(command):
    args = cli._parser().parse_args([command, "--set", "a.b=1", "c.d=2", "--set", "e.f=3", "--out", "x"])
    assert args.set == ["a.b=1", "c.d=2", "e.f=3"]


def test_hardware_overrides_have_their_own_flag():
    args = cli._parser().parse_args(["loihi", "--hw-set", 'mapping.blocksum="dense"', "--set", "run.steps=3"])
    assert args.hw_set == ['mapping.blocksum="dense"'] and args.set == ["run.steps=3"]


def test_version(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.startswith("neurojax ")


def test_readme_lists_every_command():
    table = README.read_text()
    assert [name for name in cli.SUBCOMMANDS if f"`neurojax {name}" not in table] == []


# 5. The printed timeline starts with an alphabetical list of first spikes, "-" for never.

TIMELINE = {
    "first_spike": {"input": 2, "descend": None, "selective": 6, "actor": 9},
    "first_dnf_spike_step": 6, "peak_formed_step": 24, "peak_location": "usb",
    "visited": ["usb", "hdmi", "ethernet"], "visit_steps": [24, 86, 212], "final_selection": "ethernet",
    "classifications": [{"step": 59, "class": "usb"}, {"step": 125, "class": "hdmi"},
                        {"step": 154, "class": "hdmi"}, {"step": 237, "class": "ethernet"}],
    "first_classification": {"step": 59, "class": "usb"}, "cod_steps": [61, 127],
    "cos_step": 239, "precondition_release_step": 240, "eb2_onset_step": 247, "actor_output": [0, 1, 0, 0, 1]}


def test_the_run_prints_events_in_time_order_then_first_spikes_then_where_outputs_are(tmp_path):
    lines = home.report_text(TIMELINE, "ethernet", tmp_path).splitlines()
    start, table = lines.index("timeline (step, event):"), lines.index("first spike of each population (step):")
    events = lines[start + 1:table - 1]
    steps = [int(ln.split()[0]) for ln in events]
    assert steps == sorted(steps) and len(steps) == 12
    assert any("CoD 2" in ln for ln in events) and any("peak on ethernet" in ln for ln in events)
    assert "hdmi (2 times, last at step 154)" in " ".join(events)
    assert lines[table - 1].startswith("final selection: ethernet; actor output -y, -x")
    first = " ".join(lines[table + 1:-1])
    assert "descend" in first and "never" in first and " - " not in first
    assert first.index("input") < first.index("selective") < first.index("descend")  # earliest first
    assert lines[-1] == f"outputs in {tmp_path}: summary.json, raster.png, traces.npz"


# 7. Summaries give t intervals below zero for quantities that cannot be negative.

def test_intervals_stay_in_the_quantity_range_and_need_three_values():
    recs = [{"offset_mm": v, "success": v < 5} for v in (1.0, 1.0, 2.0, 1.0, 400.0)]
    s = stats.summarize(recs, {"offset": "offset_mm", "rate": ("rate", "success")})
    lo, hi = s["offset"]["ci95"]
    assert s["offset"]["n"] == 5 and 1.0 <= lo < s["offset"]["value"] < hi <= 400.0
    assert stats.mean_ci([1.0, 1.0, 2.0, 1.0, 400.0]).lo < 0  # what the t interval gave
    assert stats.summarize(recs, {"offset": "offset_mm"}) == {"offset": s["offset"]}  # seeded: reproducible
    two = stats.summarize(recs[:2], {"offset": "offset_mm", "rate": ("rate", "success")})
    assert all(math.isnan(v) for cell in two.values() for v in cell["ci95"]) and two["offset"]["n"] == 2
    signed = stats.summarize([{"x": v} for v in (-3.0, 1.0, 2.0)], {"x": "x"})["x"]
    assert signed["ci95"][0] < -3.0  # a signed quantity keeps the t interval


def test_compiled_programs_are_kept_on_disk_unless_no_cache(tmp_path):
    """The compilation cache: a run writes its compiled programs into the cache folder; --no-cache writes none."""
    import os
    import subprocess
    import sys

    cache = tmp_path / "cache"
    env = {**os.environ, "NEUROJAX_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-m", "neurojax", "run", "--steps", "10", "--set", "run.scene=rig_cpu.toml"]
    subprocess.run(cmd + ["--out", str(tmp_path / "a"), "--no-cache"], env=env, check=True, capture_output=True)
    assert not cache.exists() or not any(cache.glob("jit_*"))
    subprocess.run(cmd + ["--out", str(tmp_path / "b")], env=env, check=True, capture_output=True)
    assert any(p.name.startswith("jit_run") for p in cache.iterdir())


def test_gpu_runs_are_deterministic_unless_xla_flags_say_otherwise(monkeypatch, tmp_path):
    """Every command turns XLA's deterministic GPU ops on; XLA_FLAGS that name the flag are kept as given."""
    import os

    from neurojax import cli
    from neurojax.cli import determinism
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    assert cli.main(["report", str(tmp_path / "missing")]) == 2
    assert os.environ["XLA_FLAGS"] == "--xla_gpu_deterministic_ops=true"
    monkeypatch.setenv("XLA_FLAGS", "--xla_gpu_deterministic_ops=false --xla_dump_to=/tmp/x")
    assert determinism.enable() == "--xla_gpu_deterministic_ops=false --xla_dump_to=/tmp/x"
    monkeypatch.setenv("XLA_FLAGS", "--xla_dump_to=/tmp/x")
    assert determinism.enable() == "--xla_dump_to=/tmp/x --xla_gpu_deterministic_ops=true"
