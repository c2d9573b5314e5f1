"""Recorded DVS events in and out: AEDAT4, EVT2/EVT3 RAW, DAT and CSV files, binned and pooled as the simulated DVS.

A recording is binned into the pipeline's steps (`dvs.bin_ms`), cropped to a sensor region, and each bin's
events per pixel go through `robot.dvs.encode` (the simulated sensor's pooling and rate code), so the
events the simulated DVS writes give back its input spikes bit for bit. Files are read and written by
faery, an optional extra (`pip install "neurojax[events]"`) imported only when a file is touched.
Every problem with a file is a one-line ValueError naming it, raised before anything is traced.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Iterable, Iterator, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from robot import dvs

FORMATS = {".aedat4": "aedat", ".raw": "evt", ".dat": "dat", ".csv": "csv"}  # suffix -> faery file type
POLARITIES = ("both", "on", "off")
INSTALL = 'pip install "neurojax[events]"'
_WORD_BYTES = {"evt2": 4, "evt2.1": 8, "evt3": 2, "dat": 8}  # an EVT or DAT file's body is whole words


@dataclasses.dataclass(frozen=True)
class EventFileOptions:
    """How a recording becomes input bins: which sensor pixels, from when, which polarities."""
    region: tuple[int, int, int, int] | None = None  # x0, y0, width, height in sensor pixels; None: the whole sensor
    start_us: int | None = None    # time of bin 0's start, microseconds; None: the first event's time
    polarity: str = "both"         # both (summed, as the simulated DVS does), on or off
    sensor: tuple[int, int] | None = None  # width, height: checked against the file's own; a CSV's size


class Recording(NamedTuple):
    """A file's events, in file order."""
    path: Path
    width: int           # sensor width, pixels
    height: int          # sensor height, pixels
    t: np.ndarray        # int64[N] timestamps, microseconds
    x: np.ndarray        # uint16[N] column
    y: np.ndarray        # uint16[N] row, 0 at the top
    on: np.ndarray       # bool[N] polarity, True = ON


class Binned(NamedTuple):
    """A recording's events as (bin, pixel of the region) pairs, sorted by bin."""
    path: Path
    bins: np.ndarray     # int32[N] step index from the start time
    pix: np.ndarray      # int32[N] row * width + column inside the region
    height: int          # region height, pixels
    width: int           # region width, pixels
    n_bins: int          # bins from the start time to the last event, inclusive
    options: EventFileOptions  # how the recording was binned
    bin_ms: float        # bin length, milliseconds


def load_faery():
    """faery, or a one-line ImportError saying how to install it."""
    try:
        import faery
    except ImportError:
        raise ImportError(f"reading or writing event files needs faery: {INSTALL}") from None
    return faery


def file_type(path: Path) -> str:
    """faery's file type for `path` from its suffix, or a ValueError listing the supported ones."""
    kind = FORMATS.get(Path(path).suffix.lower())
    if kind is None:
        raise ValueError(f"{path}: unknown event file type {Path(path).suffix!r}; supported: {', '.join(FORMATS)}")
    return kind


def _header(path: Path) -> tuple[dict[str, str], int]:
    """The `% key value` lines opening an EVT or DAT file, and the bytes they take."""
    fields, size = {}, 0
    with open(path, "rb") as f:
        for line in iter(f.readline, b""):
            if not line.startswith(b"%"):
                break
            key, _, value = line[1:].decode("latin-1").strip().partition(" ")
            fields[key.lower()] = value.strip()
            size += len(line)
    return fields, size


def _body_check(path: Path, kind: str) -> str | None:
    """The EVT version of an EVT file; a ValueError for a missing header or a body cut inside an event."""
    fields, head = _header(path)
    body = path.stat().st_size - head
    if kind == "evt":
        version = "evt" + fields.get("evt", "").rstrip("0").rstrip(".")
        if version not in ("evt2", "evt2.1", "evt3"):
            raise ValueError(f"{path}: not an EVT2/EVT3 file (no '% evt 2.0' or '% evt 3.0' header line)")
    else:
        version, body = "dat", body - 2  # a DAT body starts with its event type and size bytes
    if body < 0 or body % _WORD_BYTES[version]:
        raise ValueError(f"{path}: truncated {version.upper()} file ({body} bytes of events, not whole "
                         f"{_WORD_BYTES[version]}-byte words)")
    return version if kind == "evt" else None


def _csv_properties(faery, path: Path):
    """faery's CSV settings for a `t,x,y,p` file with or without a header line (t in microseconds)."""
    with open(path, "rb") as f:
        first = f.readline().split(b",")[0].strip()
    return dataclasses.replace(faery.CsvProperties.default(), has_header=not first.lstrip(b"-").isdigit())


def _decoder(faery, path: Path, kind: str, sensor: tuple[int, int] | None):
    """faery's decoder for `path`; its complaints become a ValueError naming the file."""
    if path.stat().st_size == 0:
        raise ValueError(f"{path}: empty file")
    version = _body_check(path, kind) if kind in ("evt", "dat") else None
    fallback = sensor or (0, 0)
    try:
        if kind == "csv":
            return faery.events_stream_from_file(path, dimensions_fallback=fallback, file_type="csv",
                                                 csv_properties=_csv_properties(faery, path))
        return faery.events_stream_from_file(path, dimensions_fallback=fallback, version_fallback=version,
                                             file_type=kind)
    except Exception as err:
        raise ValueError(f"{path}: not a readable {kind.upper()} file ({_first_line(err)})") from None


def _first_line(err: Exception) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _open(path: Path, sensor: tuple[int, int] | None):
    """(faery stream, file type, width, height) of `path`, its sensor size checked against `sensor`."""
    faery = load_faery()
    kind = file_type(path)
    if kind == "csv" and sensor is None:
        raise ValueError(f"{path}: a CSV file does not say its sensor size; give it (width, height)")
    stream = _decoder(faery, path, kind, sensor)
    width, height = (int(v) for v in stream.dimensions())
    if width < 1 or height < 1:
        raise ValueError(f"{path}: the file does not say its sensor size; give it (width, height)")
    if sensor is not None and (width, height) != tuple(sensor):
        raise ValueError(f"{path}: the file's sensor is {width}x{height}, not {sensor[0]}x{sensor[1]}")
    return stream, kind, width, height


def _chunks(path: Path, stream, kind: str, width: int, height: int) -> Iterator[np.ndarray]:
    """The file's non-empty event chunks in faery's dtype; a ValueError for a read failure or an event off the sensor."""
    seen = 0
    try:
        for ev in stream:
            outside = (ev["x"] >= width) | (ev["y"] >= height)
            if outside.any():
                i = int(np.argmax(outside))
                raise ValueError(f"{path}: event {seen + i} at x={ev['x'][i]}, y={ev['y'][i]} lies outside the "
                                 f"{width}x{height} sensor")
            seen += len(ev)
            if len(ev):
                yield ev
    except ValueError:
        raise
    except Exception as err:
        raise ValueError(f"{path}: not a readable {kind.upper()} file ({_first_line(err)})") from None


def read_events(path: str | Path, sensor: tuple[int, int] | None = None) -> Recording:
    """Every event of an AEDAT4, EVT2/EVT3 (.raw), DAT or CSV (`t,x,y,p`, t in microseconds) file.

    `sensor` (width, height) must equal the size the file states; a CSV states none and needs it.
    Raises a one-line ValueError naming the file for an unknown suffix, an empty or truncated file,
    a file of another format, no events, a size unlike `sensor`, or events outside the sensor.
    """
    path = Path(path)
    stream, kind, width, height = _open(path, sensor)
    chunks = list(_chunks(path, stream, kind, width, height))
    if not chunks:
        raise ValueError(f"{path}: no events")
    ev = np.concatenate(chunks)
    return Recording(path, width, height, ev["t"].astype(np.int64), ev["x"], ev["y"], ev["on"].astype(bool))


def _region(path: Path, options: EventFileOptions, width: int, height: int) -> tuple[int, int, int, int]:
    """`options`' region (x0, y0, w, h), checked to lie on the sensor, and its polarity checked."""
    x0, y0, w, h = options.region or (0, 0, width, height)
    if min(w, h) < 1 or x0 < 0 or y0 < 0 or x0 + w > width or y0 + h > height:
        raise ValueError(f"{path}: region x0={x0}, y0={y0}, {w}x{h} is not inside the {width}x{height} sensor")
    if options.polarity not in POLARITIES:
        raise ValueError(f"polarity {options.polarity!r}; allowed: {', '.join(POLARITIES)}")
    return x0, y0, w, h


def _bin_chunk(t: np.ndarray, x: np.ndarray, y: np.ndarray, on: np.ndarray, region: tuple[int, int, int, int],
               polarity: str, start: int, bin_ms: float) -> tuple[np.ndarray, np.ndarray]:
    """(bins int32, pixels int32) of the events from `start` inside `region` of `polarity`."""
    x0, y0, w, h = region
    keep = (t >= start) & (x >= x0) & (x < x0 + w) & (y >= y0) & (y < y0 + h)
    if polarity != "both":
        keep &= on == (polarity == "on")
    bins = np.floor((t[keep] - start) / (bin_ms * 1e3)).astype(np.int32)
    pix = (y[keep].astype(np.int32) - y0) * w + (x[keep].astype(np.int32) - x0)
    return bins, pix


def _binned(path: Path, bins: np.ndarray, pix: np.ndarray, region, start: int, t_max: int,
            options: EventFileOptions, bin_ms: float) -> Binned:
    """`Binned` of (bin, pixel) pairs, sorted by bin, with the bins up to the last event at `t_max`."""
    if start > t_max:
        raise ValueError(f"{path}: start {start} us is after the last event ({t_max} us)")
    if len(bins) > 1 and np.any(np.diff(bins) < 0):
        order = np.argsort(bins, kind="stable")
        bins, pix = bins[order], pix[order]
    n_bins = int(np.floor((t_max - start) / (bin_ms * 1e3))) + 1
    return Binned(path, bins, pix, region[3], region[2], n_bins, options, bin_ms)


def bin_events(rec: Recording, options: EventFileOptions, bin_ms: float) -> Binned:
    """The events of `options`' region and polarity as (bin, pixel) pairs, bins of `bin_ms` from the start time."""
    region = _region(rec.path, options, rec.width, rec.height)
    start = int(rec.t[0]) if options.start_us is None else int(options.start_us)
    bins, pix = _bin_chunk(rec.t, rec.x, rec.y, rec.on, region, options.polarity, start, bin_ms)
    return _binned(rec.path, bins, pix, region, start, int(rec.t.max()), options, bin_ms)


def load_binned(path: str | Path, options: EventFileOptions, bin_ms: float, steps: int) -> Binned:
    """`read_events` then `bin_events`, a chunk of the file at a time (the recording is never held whole).

    A ValueError if the recording is shorter than `steps` bins.
    """
    path = Path(path)
    stream, kind, width, height = _open(path, options.sensor)
    region = _region(path, options, width, height)
    start, t_max, parts = options.start_us, None, []
    for ev in _chunks(path, stream, kind, width, height):
        t = ev["t"].astype(np.int64)
        start = int(t[0]) if start is None else int(start)
        t_max = int(t.max()) if t_max is None else max(t_max, int(t.max()))
        parts.append(_bin_chunk(t, ev["x"], ev["y"], ev["on"], region, options.polarity, start, bin_ms))
    if not parts:
        raise ValueError(f"{path}: no events")
    binned = _binned(path, np.concatenate([b for b, _ in parts]), np.concatenate([p for _, p in parts]), region,
                     start, t_max, options, bin_ms)
    if binned.n_bins < steps:
        raise ValueError(f"{binned.path}: {binned.n_bins} bins of {bin_ms:g} ms from the start time, "
                         f"fewer than the {steps} steps asked for")
    return binned


def counts(binned: Binned, b0: int, n: int) -> np.ndarray:
    """int32[n, h, w]: events per region pixel in bins b0 .. b0 + n - 1 (zero past the recording)."""
    lo, hi = np.searchsorted(binned.bins, [b0, b0 + n])
    size = binned.height * binned.width
    flat = np.bincount((binned.bins[lo:hi].astype(np.int64) - b0) * size + binned.pix[lo:hi], minlength=n * size)
    return flat.reshape(n, binned.height, binned.width).astype(np.int32)


@jax.jit
def encode_bins(params: dvs.DVSParams, key: jax.Array, bins: jax.Array, counts: jax.Array) -> jax.Array:
    """bool[n, out, out]: `dvs.encode` of each bin's counts int32[n, H, W] with key fold_in(key, bin).

    `bins` f32[n] are the step indices, as the simulated stream folds them into its bins key.
    """
    def body(_, bc):
        b, c = bc
        return None, dvs.encode(params, jax.random.fold_in(key, b), c)

    return jax.lax.scan(body, None, (bins, counts))[1]


def file_stream(binned: Binned, dvs_cfg: dvs.DVSConfig) -> tuple[Callable, Callable]:
    """Host functions (start, advance) that give a recording's input spikes in pieces.

    start(key) -> carry; advance(carry, bins f32[n]) -> (carry, bool[n, out, out]), like the simulated
    stream of `neurojax.experiments.home_pose`, whose bins key `key` stands for here. The region is pooled
    by `dvs_cfg`'s rule (`pool`, `out_size`) as if it were the whole sensor.
    """
    params = dvs.make_params(dvs_cfg, binned.height, binned.width)

    def start(key: jax.Array):
        return key

    def advance(key, bins):
        b = np.asarray(bins)
        c = counts(binned, int(b[0]), len(b))
        return key, encode_bins(params, key, jnp.asarray(bins), jnp.asarray(c))

    return start, advance


def events_of_counts(counts: np.ndarray, b0: int, bin_us: int) -> np.ndarray:
    """faery's event array for counts int32[n, H, W] of bins b0..: a pixel's k-th of c events at k/c of its bin.

    The simulated sensor sums its polarities, so every event is written ON. Time-ordered.
    """
    faery = load_faery()
    b, y, x = np.nonzero(counts)
    c = counts[b, y, x].astype(np.int64)
    rep = np.repeat(np.arange(len(c)), c)
    k = np.arange(len(rep)) - np.repeat(np.cumsum(c) - c, c)
    t = (b0 + b[rep]).astype(np.int64) * bin_us + k * bin_us // c[rep]
    order = np.argsort(t, kind="stable")
    ev = np.zeros(len(t), faery.EVENTS_DTYPE)
    ev["t"], ev["x"], ev["y"], ev["on"] = t[order], x[rep][order], y[rep][order], True
    return ev


def write_events(path: str | Path, chunks: Iterable[np.ndarray], bin_ms: float, sensor: tuple[int, int]) -> int:
    """Write bins of counts (an iterable of int32[n, H, W], consecutive from bin 0) as an event file.

    The format follows the suffix (`FORMATS`; .raw is EVT3, .dat DAT2). `sensor` is (width, height).
    Returns the number of events written.
    """
    faery, path = load_faery(), Path(path)
    kind = file_type(path)
    bin_us = int(round(bin_ms * 1e3))
    if abs(bin_us - bin_ms * 1e3) > 1e-6:
        raise ValueError(f"bin_ms {bin_ms} is not a whole number of microseconds")
    written = [0]

    def events() -> Iterator[np.ndarray]:
        b0 = 0
        for c in chunks:
            ev = events_of_counts(np.asarray(c), b0, bin_us)
            b0 += len(c)
            written[0] += len(ev)
            if len(ev):
                yield ev

    from faery import file_encoder
    file_encoder.events_to_file(events(), path, tuple(sensor), version={"evt": "evt3", "dat": "dat2"}.get(kind),
                                zero_t0=False, file_type=kind)
    return written[0]
