"""Resumable batch sweeps: run items in compiled chunks and append each chunk's records to a CSV.

`neurojax trials` (robot trial sweeps) and `neurojax scan` (parameter scans) both hand `run_sweep` a
list of items (plain dicts such as {"trial": 3, "seed": 3, "target": "usb"}) and a `run_chunk`
callable that simulates a list of items in one batched, compiled call. Each finished chunk is
appended to `out_dir/records.csv` and fsynced, so an interrupted sweep loses only the chunk in
flight; `resume=True` skips the items already recorded. `out_dir/meta.json` holds the sweep's
arguments and its provenance (code, configs, weights: `neurojax.experiments.provenance`); a resume
with different arguments, or another commit, config or weights unless allowed, is refused. Format
and semantics: docs/sweeps.md.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from neurojax.experiments import progress

RECORDS = "records.csv"
META = "meta.json"
META_VERSION = 1
PROVENANCE, RESUMED = "provenance", "resumed"   # meta.json: the first run's provenance, then each resume's

_INT = re.compile(r"[+-]?\d+")
_BOOLS = {"true": True, "false": False}


class SweepError(ValueError):
    """A sweep cannot start or resume safely: existing records, changed arguments or bad records."""


# ---------------------------------------------------------------------------------------------
# Cells: one record value <-> one CSV cell.
# ---------------------------------------------------------------------------------------------

def _plain(value: Any) -> Any:
    """Turn numpy / JAX scalars and arrays into Python scalars and (nested) lists."""
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "__array__") and not isinstance(value, (str, bytes)):
        arr = np.asarray(value)
        return arr.item() if arr.ndim == 0 else arr.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def encode_cell(value: Any) -> str:
    """Encode one record value as a CSV cell.

    None -> "", bools -> "true"/"false", ints -> decimal, floats -> shortest round-trip repr ("nan",
    "inf", "-inf"), strings as they are, lists/tuples/arrays/dicts -> JSON (NaN written as NaN).
    """
    value = _plain(value)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    raise SweepError(f"cannot store a {type(value).__name__} in records.csv: {value!r}; "
                     "use None, bool, int, float, str, a list/tuple/array or a dict")


def _float(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def _json(cell: str) -> Any:
    if not cell.startswith(("[", "{")):
        return None
    try:
        return json.loads(cell)
    except json.JSONDecodeError:
        return None


def _column_decoder(cells: Iterable[str]) -> Callable[[str], Any]:
    """Pick the narrowest type that every non-empty cell of a column parses as.

    Order: bool, int, float, JSON list/dict, str. A column is decoded as one type, so a string
    column holding "nan" next to "usb" stays strings; empty cells decode to None in every column.
    """
    cells = [c for c in cells if c != ""]
    if all(c.lower() in _BOOLS for c in cells):
        return lambda c: _BOOLS[c.lower()]
    if all(_INT.fullmatch(c) for c in cells):
        return int
    if all(_float(c) is not None for c in cells):
        return float
    if all(_json(c) is not None for c in cells):
        return json.loads
    return str


# ---------------------------------------------------------------------------------------------
# records.csv
# ---------------------------------------------------------------------------------------------

def _read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and raw cell rows of a records CSV (empty header when the file is missing or empty)."""
    if not path.is_file():
        return [], []
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        return [], []
    return rows[0], [r for r in rows[1:] if r]


def _read_header(path: Path) -> list[str]:
    """The header row alone, without reading the data rows (appends stay cheap on large files)."""
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as f:
        return next(csv.reader(f), [])


def read_records(path: str | Path) -> list[dict]:
    """Read a records CSV written by `append_records` / `run_sweep` into a list of dicts.

    Cells are decoded column by column (see `_column_decoder`): bools, ints, floats (NaN, inf),
    JSON lists and dicts, strings; empty cells become None. Accepts the sweep folder or the file.
    """
    path = Path(path)
    path = path / RECORDS if path.is_dir() else path
    header, rows = _read_rows(path)
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise SweepError(f"{path}: data row {i + 1} has {len(r)} cells, the header has {len(header)}")
    decoders = [_column_decoder(col) for col in zip(*rows)] if rows else []
    return [{h: (None if c == "" else d(c)) for h, d, c in zip(header, decoders, r)} for r in rows]


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ValueError('records as a DataFrame or Parquet need pandas and pyarrow: pip install "neurojax[tables]"') from None
    return pandas


def records_frame(path: str | Path):
    """A records CSV (or its sweep folder) as a pandas DataFrame, cells decoded as `read_records` does."""
    pd = _pandas()
    path = Path(path)
    path = path / RECORDS if path.is_dir() else path
    return pd.DataFrame.from_records(read_records(path), columns=_read_header(path))


def write_parquet(path: str | Path) -> Path:
    """Write `records.parquet` beside a records CSV; list and dict cells are stored as JSON text."""
    path = Path(path)
    path = path / RECORDS if path.is_dir() else path
    frame = records_frame(path)
    for col in frame.columns:
        if frame[col].map(lambda v: isinstance(v, (list, dict))).any():
            frame[col] = frame[col].map(lambda v: None if v is None else json.dumps(v))
    out = path.with_suffix(".parquet")
    frame.to_parquet(out, index=False)
    return out


def read_records_count(path: str | Path) -> int:
    """Number of data rows in a records CSV (0 when it is missing, empty or header-only)."""
    return len(_read_rows(Path(path))[1])


def _order_columns(header: Sequence[str], records: Sequence[Mapping]) -> list[str]:
    """The file's header, or (new file) the first record's fields in order; every record must match."""
    cols = list(header) if header else list(records[0])
    for i, rec in enumerate(records):
        if set(rec) != set(cols):
            extra, missing = sorted(set(rec) - set(cols)), sorted(set(cols) - set(rec))
            raise SweepError(f"record {i} of the chunk does not match the columns of records.csv: "
                             f"extra fields {extra}, missing fields {missing}")
    return cols


def _fsync_dir(path: Path) -> None:
    """Make a newly created file's directory entry durable (no-op where unsupported)."""
    if hasattr(os, "O_DIRECTORY"):
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def append_records(path: str | Path, records: Sequence[Mapping]) -> None:
    """Append `records` to the CSV at `path` in one write, then flush and fsync.

    The header is written once, when the file is new or empty, in the first record's field order;
    later records must have exactly those fields (order may differ). All cells are encoded before
    anything is written, so a record that cannot be stored leaves the file untouched.
    """
    path = Path(path)
    if not records:
        return
    header = _read_header(path)
    cols = _order_columns(header, records)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if not header:
        writer.writerow(cols)
    writer.writerows([encode_cell(rec[c]) for c in cols] for rec in records)
    new = not path.exists()
    with path.open("a", newline="", encoding="utf-8") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    if new:
        _fsync_dir(path.parent)


def _repair_tail(path: Path) -> bool:
    """Drop a partial last line left by a process killed mid-write; True when something was cut."""
    if not path.is_file() or path.stat().st_size == 0:
        return False
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return False
    with path.open("r+b") as f:
        f.truncate(data.rfind(b"\n") + 1)
        f.flush()
        os.fsync(f.fileno())
    return True


# ---------------------------------------------------------------------------------------------
# meta.json
# ---------------------------------------------------------------------------------------------

def _canonical(value: Any) -> Any:
    """JSON round trip with sorted keys, so tuples equal lists and numpy scalars equal Python ones."""
    return json.loads(json.dumps(_plain(value), sort_keys=True))


def _items_digest(items: Sequence[Mapping]) -> str:
    text = json.dumps(_canonical(list(items)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def sweep_meta(items: Sequence[Mapping], key_fields: Sequence[str], meta: Mapping | None) -> dict:
    """The arguments a resume must repeat: the caller's `meta`, the key fields and the items.

    The items are stored as their count and a SHA-256 of their canonical JSON. `chunk_size` and
    `progress` are not part of it: a resume may use another chunk size (e.g. after running out of
    memory) because each record depends only on its item.
    """
    user = _canonical(dict(meta or {}))
    reserved = {"neurojax_sweep", "key_fields", "n_items", "items_sha256", PROVENANCE, RESUMED} & set(user)
    if reserved:
        raise SweepError(f"meta may not use the reserved fields {sorted(reserved)}")
    return {"neurojax_sweep": META_VERSION, "key_fields": list(key_fields), "n_items": len(items),
            "items_sha256": _items_digest(items), **user}


def _write_json(path: Path, value: Any) -> None:
    """Write JSON atomically: a temporary file, fsync, then rename over `path`."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as f:
        json.dump(value, f, indent=2, sort_keys=True)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def meta_differences(old: Mapping, new: Mapping) -> list[str]:
    """Human-readable `field: old -> new` lines for every top-level field that differs."""
    fields = sorted(set(old) | set(new), key=lambda k: (k == "items_sha256", k))
    missing = "<absent>"
    same = lambda k: json.dumps(old.get(k, missing), sort_keys=True) == json.dumps(  # noqa: E731
        new.get(k, missing), sort_keys=True)
    return [f"{k}: {old.get(k, missing)!r} -> {new.get(k, missing)!r}" for k in fields if not same(k)]


def _check_meta(path: Path, new: Mapping) -> dict:
    """The recorded meta.json, after checking its arguments (provenance apart) equal `new`."""
    old = json.loads(path.read_text(encoding="utf-8"))
    diffs = meta_differences({k: v for k, v in old.items() if k not in (PROVENANCE, RESUMED)}, new)
    if diffs:
        raise SweepError(f"cannot resume the sweep in {path.parent}: its arguments differ from the "
                         f"recorded ones in {path.name} ({'; '.join(diffs)}); rerun with the original "
                         "arguments or choose another --out")
    return old


# ---------------------------------------------------------------------------------------------
# Progress
# ---------------------------------------------------------------------------------------------

def progress_line(done: int, total: int, ran: int, elapsed_s: float, unit: str = "trials") -> str:
    """One progress line (`experiments.progress.line`); the rate counts only the `ran` items of this process
    (`done` includes those a resume skipped; the first chunk's time includes JIT compilation)."""
    return progress.line("", done, total, unit, elapsed_s, ran / elapsed_s if elapsed_s > 0 and ran else math.nan)


def _show(stream: TextIO, line: str, tty: bool) -> None:
    """Redraw the line in place on a terminal; print one line per call otherwise (logs, CI)."""
    stream.write(f"\r{line}\x1b[K" if tty else f"{line}\n")
    stream.flush()


# ---------------------------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------------------------

def item_key(item: Mapping, key_fields: Sequence[str]) -> tuple[str, ...]:
    """An item's (or record's) key as encoded cells, so keys compare exactly as they are stored."""
    return tuple(encode_cell(item[k]) for k in key_fields)


def _check_items(items: Sequence[Mapping], key_fields: Sequence[str]) -> None:
    if not key_fields:
        raise SweepError("key_fields must name at least one item field, e.g. ('trial',)")
    seen: dict[tuple[str, ...], int] = {}
    for i, item in enumerate(items):
        missing = [k for k in key_fields if k not in item]
        if missing:
            raise SweepError(f"item {i} lacks the key fields {missing}: {dict(item)!r}")
        key = item_key(item, key_fields)
        if key in seen:
            raise SweepError(f"items {seen[key]} and {i} share the key "
                             f"{dict(zip(key_fields, key))}; keys must be unique")
        seen[key] = i


def _merge(item: Mapping, record: Mapping, index: int) -> dict:
    """The stored record: the item's fields first, then the result fields (which may not contradict)."""
    if not isinstance(record, Mapping):
        raise SweepError(f"run_chunk returned a {type(record).__name__} for item {index}; expected a dict")
    clash = [k for k in item if k in record and encode_cell(item[k]) != encode_cell(record[k])]
    if clash:
        raise SweepError(f"record for item {dict(item)!r} contradicts its item in fields {clash}")
    return {**item, **record}


def _chunk_records(chunk: list[dict], records: Sequence[Mapping]) -> list[dict]:
    """The stored records of a chunk, given what `run_chunk` returned for it."""
    records = list(records)
    if len(records) != len(chunk):
        raise SweepError(f"run_chunk returned {len(records)} records for a chunk of {len(chunk)} items")
    return [_merge(it, rec, i) for i, (it, rec) in enumerate(zip(chunk, records))]


def check_resumable(out_dir: str | Path, resume: bool, provenance: Mapping | None = None,
                    allow_provenance_change: bool = False) -> None:
    """The checks of `run_sweep` that need no items, cheap enough to call before building anything:
    without `resume`, `out_dir` holds no records; with it, there is a sweep to resume and (given a
    `provenance`) its commit, configs and weights are unchanged unless `allow_provenance_change`."""
    from neurojax.experiments.provenance import check_resume
    out = Path(out_dir)
    csv_path, meta_path = out / RECORDS, out / META
    if not resume:
        if read_records_count(csv_path):
            raise SweepError(f"{csv_path} already holds records; pass --resume to continue that "
                             "sweep or choose another --out (records are never overwritten)")
        return
    if not meta_path.is_file():
        if read_records_count(csv_path):
            raise SweepError(f"cannot resume {out}: it has {RECORDS} but no {META} to check the "
                             "arguments against; choose another --out")
        raise SweepError(f"--resume: {out} holds no sweep to resume (no {META}); run without --resume")
    if provenance is not None:
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        check_resume(old.get(PROVENANCE), provenance, out, allow_provenance_change)


def _prepare(out: Path, meta: dict, key_fields: Sequence[str], resume: bool, provenance: Mapping | None = None,
             allow_provenance_change: bool = False) -> set[tuple[str, ...]]:
    """Create or check `out`, write or check meta.json (and provenance); return the keys already recorded."""
    csv_path, meta_path = out / RECORDS, out / META
    check_resumable(out, resume, provenance, allow_provenance_change)
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        csv_path.unlink(missing_ok=True)
        _write_json(meta_path, {**meta, PROVENANCE: dict(provenance)} if provenance is not None else meta)
        return set()
    old = _check_meta(meta_path, meta)
    if provenance is not None:
        _write_json(meta_path, {**old, RESUMED: [*old.get(RESUMED, []), dict(provenance)]})
    if _repair_tail(csv_path):
        sys.stderr.write(f"warning: dropped a partial last line of {csv_path}\n")
    header, rows = _read_rows(csv_path)
    missing = [k for k in key_fields if k not in header]
    if rows and missing:
        raise SweepError(f"{csv_path} has no column for the key fields {missing}")
    idx = [header.index(k) for k in key_fields] if rows else []
    return {tuple(r[i] for i in idx) for r in rows}


def run_sweep(run_chunk: Callable[[list[dict]], Sequence[Mapping]], items: Sequence[Mapping],
              out_dir: str | Path, chunk_size: int, resume: bool, key_fields: Sequence[str],
              progress: bool = True, *, meta: Mapping | None = None, unit: str = "trials",
              stream: TextIO | None = None, provenance: Mapping | None = None,
              allow_provenance_change: bool = False, executor: Executor | None = None) -> list[dict]:
    """Run `items` through `run_chunk` in chunks, appending each chunk's records to records.csv.

    Args:
      run_chunk: list of item dicts -> one record dict per item, in order (one batched, compiled
        call; the last chunk may be shorter than `chunk_size`, pad inside if recompiling matters).
        Each stored record is the item's fields followed by the record's fields.
      items: dicts of JSON-able values; `key_fields` must identify each item uniquely.
      out_dir: folder for records.csv and meta.json (created if missing).
      chunk_size: items per `run_chunk` call, >= 1.
      resume: continue a sweep in `out_dir`, skipping items whose key is already recorded.
        Without it an `out_dir` that already holds records is refused.
      key_fields: item fields that identify an item, e.g. ("trial",).
      progress: show done/total, rate and ETA on `stream` (stderr): one line redrawn on a
        terminal, one line per chunk otherwise.
      meta: the caller's arguments (JSON-able: config path, overrides, seed, ...), stored in
        meta.json with the items' digest; a resume whose arguments differ is refused by field name.
      unit: what the progress line counts ("trials", "points").
      provenance: `neurojax.experiments.provenance.collect()` of this process, stored in meta.json;
        a resume whose commit, configs or weights differ is refused unless `allow_provenance_change`
        (then this provenance is appended to meta.json's `resumed`).
      executor: run the chunks in parallel on this `concurrent.futures.Executor` (`run_chunk` must then
        pickle, e.g. a module-level function, for a process pool); records are still appended chunk by
        chunk in item order, each as soon as it and every chunk before it are done, so records.csv is
        the serial run's. Interrupted, the chunks not yet started are cancelled.
    Returns: every record in records.csv, decoded (`read_records`), in file order.
    Raises: SweepError for existing records without resume, a resume with nothing to resume,
      changed arguments or malformed records; ProvenanceError for a changed provenance; whatever
      `run_chunk` raises, after the chunks before it are on disk; a KeyboardInterrupt is re-raised
      with the message "interrupted: N of M recorded in DIR; rerun with --resume" (the command
      prints it and exits 130).
    """
    if chunk_size < 1:
        raise SweepError(f"chunk_size must be >= 1, got {chunk_size}")
    items = [dict(it) for it in items]
    _check_items(items, key_fields)
    out = Path(out_dir)
    done_keys = _prepare(out, sweep_meta(items, key_fields, meta), key_fields, resume, provenance,
                         allow_provenance_change)
    todo = [it for it in items if item_key(it, key_fields) not in done_keys]
    stream = stream or sys.stderr
    tty = bool(getattr(stream, "isatty", lambda: False)())
    done, ran, t0 = len(items) - len(todo), 0, time.monotonic()
    chunks = [todo[start:start + chunk_size] for start in range(0, len(todo), chunk_size)]
    pending = []
    try:
        if progress:
            _show(stream, progress_line(done, len(items), ran, 0.0, unit), tty)
        pending = [executor.submit(run_chunk, c) for c in chunks] if executor is not None else []
        for i, chunk in enumerate(chunks):
            result = pending[i].result() if executor is not None else run_chunk(chunk)
            append_records(out / RECORDS, _chunk_records(chunk, result))
            done, ran = done + len(chunk), ran + len(chunk)
            if progress:
                _show(stream, progress_line(done, len(items), ran, time.monotonic() - t0, unit), tty)
    except KeyboardInterrupt as err:
        raise KeyboardInterrupt(interrupted_line(read_records_count(out / RECORDS), len(items), out)) from err
    finally:
        for f in pending:
            f.cancel()
        if progress and tty:
            stream.write("\n")
            stream.flush()
    return read_records(out / RECORDS)


def interrupted_line(done: int, total: int, out: Path) -> str:
    """What an interrupted sweep tells its user: how much is on disk and how to continue."""
    return f"interrupted: {done} of {total} recorded in {out}; rerun with --resume"
