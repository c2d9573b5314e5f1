"""Read speed of the event-file libraries on one synthetic recording, written once per format by faery.

Usage: python benchmarks/bench_event_readers.py [--events 2000000] [--reps 3] [--dir DIR]
Needs faery, aedat, expelliarmus and dv-processing installed (the candidates for neurojax.bridges).
The events are 640x480, random pixels and polarities, timestamps increasing over about 6 s (a dense
DVS recording). Each (library, format) pair reads the whole file into numpy arrays t, x, y, p; the
best of --reps reads is reported as one JSON line, with the event count and whether the arrays
equal the written ones.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

WIDTH, HEIGHT = 640, 480


def synthetic(n: int, seed: int = 0) -> np.ndarray:
    """n events in faery's dtype (t u8 in microseconds, x, y u2, on bool), t non-decreasing."""
    import faery
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, faery.EVENTS_DTYPE)
    ev["t"] = np.sort(rng.integers(0, 3 * n, n))
    ev["x"] = rng.integers(0, WIDTH, n)
    ev["y"] = rng.integers(0, HEIGHT, n)
    ev["on"] = rng.random(n) < 0.5
    return ev


def write_all(ev: np.ndarray, folder: Path) -> dict[str, Path]:
    """The events as AEDAT4, EVT3, EVT2, DAT and CSV files written by faery."""
    import faery
    paths = {"aedat4": folder / "ev.aedat4", "evt3": folder / "ev3.raw", "evt2": folder / "ev2.raw",
             "dat": folder / "ev.dat", "csv": folder / "ev.csv"}
    versions = {"evt3": "evt3", "evt2": "evt2", "dat": "dat2"}
    for fmt, path in paths.items():
        faery.events_stream_from_array(ev.copy(), (WIDTH, HEIGHT)).to_file(path, version=versions.get(fmt),
                                                                           zero_t0=False)
    return paths


def read_faery(path: Path, fmt: str):
    import faery
    version = {"evt2": "evt2", "evt3": "evt3"}.get(fmt)
    chunks = list(faery.events_stream_from_file(path, version_fallback=version))
    ev = np.concatenate(chunks)
    return ev["t"], ev["x"], ev["y"], ev["on"]


def read_aedat(path: Path, fmt: str):
    import aedat
    chunks = [packet["events"] for packet in aedat.Decoder(path) if "events" in packet]
    ev = np.concatenate(chunks)
    return ev["t"], ev["x"], ev["y"], ev["on"]


def read_expelliarmus(path: Path, fmt: str):
    from expelliarmus import Wizard
    ev = Wizard(encoding={"dat": "dat"}.get(fmt, fmt)).read(path)
    return ev["t"], ev["x"], ev["y"], ev["p"]


def read_dv(path: Path, fmt: str):
    import dv_processing as dv
    rec = dv.io.MonoCameraRecording(str(path))
    chunks = []
    while rec.isRunning():
        batch = rec.getNextEventBatch()
        if batch is not None and len(batch) > 0:
            chunks.append(batch.numpy())
    ev = np.concatenate(chunks)
    return ev["timestamp"], ev["x"], ev["y"], ev["polarity"]


READERS = {"faery": (read_faery, ("aedat4", "evt3", "evt2", "dat", "csv")),
           "aedat": (read_aedat, ("aedat4",)),
           "expelliarmus": (read_expelliarmus, ("evt3", "evt2", "dat")),
           "dv-processing": (read_dv, ("aedat4",))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--events", type=int, default=2_000_000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--dir", type=Path, default=None, help="where to write the files (default: a temporary folder)")
    a = ap.parse_args()
    ev = synthetic(a.events)
    with tempfile.TemporaryDirectory() as tmp:
        folder = a.dir or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        paths = write_all(ev, folder)
        print(json.dumps({"wrote": {f: p.stat().st_size for f, p in paths.items()}, "events": a.events,
                          "write_s_all_formats": round(time.perf_counter() - t0, 2)}))
        for lib, (read, formats) in READERS.items():
            for fmt in formats:
                best, result, error = float("inf"), None, None
                for _ in range(a.reps):
                    t1 = time.perf_counter()
                    try:
                        result = read(paths[fmt], fmt)
                    except Exception as err:  # a library that cannot read a format is a finding, not a crash
                        error = f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
                        break
                    best = min(best, time.perf_counter() - t1)
                line = {"library": lib, "format": fmt, "bytes": paths[fmt].stat().st_size}
                if error:
                    line["error"] = error
                else:
                    t, x, y, p = result
                    differ = [k for u, k in ((t, "t"), (x, "x"), (y, "y"), (p, "on"))
                              if len(u) != len(ev) or not np.array_equal(np.asarray(u, np.int64), ev[k].astype(np.int64))]
                    line.update(n=int(len(t)), s=round(best, 4), mev_per_s=round(len(t) / best / 1e6, 1),
                                same=not differ, **({"differ": differ} if differ else {}))
                print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
