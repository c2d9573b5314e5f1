"""Recorded events in (neurojax.bridges.event_files): the simulated DVS's events survive a file bit for bit,
every bad file is a one-line error naming it before anything is traced, and faery stays optional."""
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from neurojax import cli
from neurojax.bridges import event_files as ef
from neurojax.experiments import home_pose as home

pytest.importorskip("faery")

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
STEPS = 32


@pytest.fixture(scope="module")
def rig():
    return home.load_rig("rig_cpu.toml")


@pytest.fixture(scope="module")
def simulated(rig):
    """The CPU rig's home pose, seed 3: events per pixel int32[T, 120, 160] and input spikes bool[T, 80, 80]."""
    start, advance = home.home_stream(rig, counts=True)
    _, (counts, spikes) = advance(start(jax.random.PRNGKey(3)), STEPS)
    return np.asarray(counts), np.asarray(spikes)


def _write(path, counts, rig):
    ef.write_events(path, [counts[:10], counts[10:]], rig.dvs.bin_ms, (counts.shape[2], counts.shape[1]))
    return path


def _spikes_from(path, rig, steps=STEPS, **options):
    binned = ef.load_binned(path, ef.EventFileOptions(**options), rig.dvs.bin_ms, steps)
    start, advance = home.recorded_event_stream(rig, binned)
    return binned, np.asarray(advance(start(jax.random.PRNGKey(3)), steps)[1])


def test_the_simulated_stream_is_the_counted_one_without_the_counts(rig, simulated):
    start, advance = home.home_stream(rig)
    _, spikes = advance(start(jax.random.PRNGKey(3)), STEPS)
    assert np.array_equal(np.asarray(spikes), simulated[1])


@pytest.mark.parametrize("suffix", [".aedat4", ".raw", ".dat", ".csv"])
def test_written_events_read_back_give_the_simulated_spikes(tmp_path, rig, simulated, suffix):
    counts, spikes = simulated
    path = _write(tmp_path / f"ev{suffix}", counts, rig)
    sensor = (160, 120) if suffix == ".csv" else None
    binned, read = _spikes_from(path, rig, sensor=sensor)
    assert binned.n_bins == STEPS
    assert np.array_equal(ef.counts(binned, 0, STEPS), counts)
    assert np.array_equal(read, spikes) and spikes.sum() > 1000
    rec = ef.read_events(path, sensor)
    assert (rec.width, rec.height) == (160, 120) and len(rec.t) == counts.sum()
    assert rec.t.min() == 0 and rec.t.max() < STEPS * 20_000 and np.all(np.diff(rec.t) >= 0)


def test_camera_then_run_on_its_file_equals_the_simulated_run(tmp_path, monkeypatch):
    """`neurojax camera --seed S` writes the events `neurojax run --seed S` senses: same spikes, same outcome."""
    from neurojax.paper import load_config
    monkeypatch.setattr("neurojax.experiments.figures.raster", lambda *a, **k: None)
    cam = tmp_path / "cam"
    assert cli.main(["camera", "--config", str(ROOT / "configs" / "rig_cpu.toml"), "--seed", "7",
                     "--bins", str(STEPS), "--out", str(cam)]) == 0
    cfg = load_config(None, ['run.scene="rig_cpu.toml"', "run.seed=7", f"run.steps={STEPS}", 'run.target="usb"'])
    sim = home.run_and_report(cfg, tmp_path / "sim")
    rec = home.run_and_report(cfg, tmp_path / "rec", recording=home.load_recording(cfg, cam / "events.aedat4"))
    a, b = np.load(tmp_path / "sim" / "traces.npz"), np.load(tmp_path / "rec" / "traces.npz")
    assert sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    assert rec["timeline"]["actor_output"] == sim["timeline"]["actor_output"]
    assert rec["timeline"]["final_selection"] == sim["timeline"]["final_selection"]
    assert rec["summary"]["events_file"] == str(cam / "events.aedat4")
    # the command line: without --seed, a camera file's run takes the camera's seed (camera_summary.json)
    assert cli.main(["run", "--events", str(cam / "events.aedat4"), "--set", 'run.scene="rig_cpu.toml"',
                     "--steps", str(STEPS), "--target", "usb", "--out", str(tmp_path / "cli")]) == 0
    c = np.load(tmp_path / "cli" / "traces.npz")
    assert all(np.array_equal(a[k], c[k]) for k in a.files)


def test_the_committed_files_read_as_written():
    """tests/data/make_event_files.py wrote them (CPU rig, seed 0): 6 bins of EVT3 and the first as AEDAT4."""
    raw = ef.bin_events(ef.read_events(DATA / "home_cpu_seed0.raw"), ef.EventFileOptions(), 20.0)
    first = ef.bin_events(ef.read_events(DATA / "home_cpu_seed0.aedat4"), ef.EventFileOptions(), 20.0)
    assert (raw.width, raw.height, raw.n_bins, first.n_bins) == (160, 120, 6, 1)
    per_bin = ef.counts(raw, 0, 6).sum(axis=(1, 2)).tolist()
    assert per_bin == [11794, 10925, 10803, 10763, 10700, 10676]
    assert np.array_equal(ef.counts(first, 0, 1), ef.counts(raw, 0, 1))


def _csv(path, rows, header=True):
    path.write_text(("t,x,y,p\n" if header else "") + "".join(f"{t},{x},{y},{p}\n" for t, x, y, p in rows))
    return path


def test_region_start_and_polarity(tmp_path):
    rows = [(100, 5, 6, 1), (25_000, 10, 12, 0), (25_001, 10, 12, 1), (61_000, 79, 59, 1), (61_000, 0, 0, 1)]
    path = _csv(tmp_path / "ev.csv", rows, header=False)
    rec = ef.read_events(path, (80, 60))
    whole = ef.bin_events(rec, ef.EventFileOptions(), 20.0)
    assert whole.n_bins == 4 and whole.bins.tolist() == [0, 1, 1, 3, 3]
    c = ef.counts(whole, 0, 4)
    assert c[0, 6, 5] == 1 and c[1, 12, 10] == 2 and c[3, 59, 79] == 1 and c.sum() == 5
    region = ef.counts(ef.bin_events(rec, ef.EventFileOptions(region=(10, 12, 70, 48)), 20.0), 0, 4)
    assert region.shape == (4, 48, 70) and region[1, 0, 0] == 2 and region[3, 47, 69] == 1 and region.sum() == 3
    late = ef.bin_events(rec, ef.EventFileOptions(start_us=25_001), 20.0)
    assert late.bins.tolist() == [0, 1, 1] and late.n_bins == 2
    off = ef.counts(ef.bin_events(rec, ef.EventFileOptions(polarity="off"), 20.0), 0, 4)
    assert off.sum() == 1 and off[1, 12, 10] == 1


def test_a_larger_sensor_pools_to_the_same_field_as_the_rig(tmp_path, rig):
    """Average pooling is per pixel: a 2x finer sensor with 4 events per fine pixel pools as 4 per coarse pixel."""
    from robot import dvs
    fine = np.full((1, 240, 320), 4, np.int32)
    binned = ef.bin_events(ef.read_events(_write(tmp_path / "fine.raw", fine, rig)), ef.EventFileOptions(), 20.0)
    params = dvs.make_params(rig.dvs, binned.height, binned.width)
    pooled = params.pool_rows @ ef.counts(binned, 0, 1)[0].astype(np.float32) @ params.pool_cols.T
    assert pooled.shape == (80, 80) and np.allclose(pooled, 4.0)


BAD = {
    "unknown suffix": ("ev.txt", b"t,x,y,p\n1,2,3,1\n", "unknown event file type '.txt'"),
    "empty": ("ev.aedat4", b"", "empty file"),
    "another format": ("ev.aedat4", b"hello world\n" * 20, "not a readable AEDAT file"),
    "EVT without its header": ("ev.raw", b"\x00\x80" * 20, "not an EVT2/EVT3 file"),
    "DAT cut inside an event": ("ev.dat", None, "truncated DAT file"),
    "EVT3 cut inside a word": ("ev.raw", None, "truncated EVT3 file"),
    "AEDAT4 cut short": ("ev.aedat4", None, "not a readable AEDAT file"),
    "CSV with a broken line": ("ev.csv", b"t,x,y,p\n1,2,3,1\n5,6\n", "not a readable CSV file"),
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_file_is_one_line_naming_it(tmp_path, rig, simulated, case):
    name, data, message = BAD[case]
    path = tmp_path / name
    if data is None:
        whole = _write(tmp_path / ("whole" + path.suffix), simulated[0][:3], rig).read_bytes()
        data = whole[:-1] if path.suffix != ".aedat4" else whole[: len(whole) // 2]
    path.write_bytes(data)
    with pytest.raises(ValueError) as err:
        ef.load_binned(path, ef.EventFileOptions(sensor=(160, 120) if path.suffix == ".csv" else None), 20.0, 1)
    text = str(err.value)
    assert message in text and str(path) in text and "\n" not in text


def test_sensor_region_and_length_errors(tmp_path, rig, simulated):
    raw = _write(tmp_path / "ev.raw", simulated[0][:3], rig)
    cases = [
        (raw, ef.EventFileOptions(sensor=(640, 480)), 1, "the file's sensor is 160x120, not 640x480"),
        (raw, ef.EventFileOptions(region=(100, 0, 80, 80)), 1, "is not inside the 160x120 sensor"),
        (raw, ef.EventFileOptions(), 4, "3 bins of 20 ms from the start time, fewer than the 4 steps"),
        (raw, ef.EventFileOptions(start_us=10**9), 1, "is after the last event"),
        (_csv(tmp_path / "wide.csv", [(0, 170, 5, 1)]), ef.EventFileOptions(sensor=(160, 120)), 1,
         "x=170"),
        (_csv(tmp_path / "size.csv", [(0, 1, 5, 1)]), ef.EventFileOptions(), 1, "does not say its sensor size"),
        (_csv(tmp_path / "none.csv", []), ef.EventFileOptions(sensor=(160, 120)), 1, "no events"),
    ]
    for path, options, steps, message in cases:
        with pytest.raises(ValueError) as err:
            ef.load_binned(path, options, 20.0, steps)
        assert message in str(err.value) and str(path) in str(err.value), (message, str(err.value))


def test_the_cli_says_a_bad_file_in_one_line_before_building_anything(tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("the pipeline was built before the file was checked")
    monkeypatch.setattr("neurojax.paper.wiring.build_pipeline", never)
    bad = tmp_path / "cut.aedat4"
    bad.write_bytes(b"#!AER-DAT4.0\r\n\x00")
    assert cli.main(["run", "--events", str(bad), "--steps", "5", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("neurojax run: error: ") and str(bad) in err[0]


def test_without_faery_neurojax_imports_and_a_read_says_how_to_install(tmp_path, monkeypatch, capsys):
    code = ("import sys; sys.modules['faery'] = None\n"
            "import neurojax, neurojax.bridges, neurojax.experiments.home_pose, neurojax.cli.run, neurojax.cli.camera\n"
            "from neurojax.bridges import event_files\n"
            "try:\n    event_files.read_events('x.aedat4')\n"
            "except ImportError as err:\n    print(err)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.strip() == 'reading or writing event files needs faery: pip install "neurojax[events]"'
    monkeypatch.setitem(sys.modules, "faery", None)
    path = tmp_path / "ev.aedat4"
    path.write_bytes(b"x")
    assert cli.main(["run", "--events", str(path), "--steps", "5", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install "neurojax[events]"' in err[0]
