"""Are two runs' outputs the same? Compares two `neurojax run` traces.npz files array by array, or two
`neurojax trials` records.csv (or `neurojax reproduce` fixed.json) files cell by cell on the columns
both have (e.g. code before and after a change, or one command on two devices). Prints how many records
are identical and how many differ in each column, then every differing cell; exit code 1 if anything does.

    python benchmarks/same_outputs.py runs/before/usb/traces.npz runs/after/usb/traces.npz
    python benchmarks/same_outputs.py runs/before/tr16/records.csv runs/after/tr16/records.csv
    python benchmarks/same_outputs.py docs/results/reproduce_eval_mjx/fixed.json docs/results/archive/reproduce_eval_cpu_476ba8e0/fixed.json
"""
from __future__ import annotations

import csv
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np


def traces(a: Path, b: Path) -> list[str]:
    x, y = np.load(a), np.load(b)
    out = [f"{k}: only in one file" for k in sorted(set(x.files) ^ set(y.files))]
    out += [f"{k}: differs" for k in sorted(set(x.files) & set(y.files)) if not np.array_equal(x[k], y[k])]
    print(f"{len(set(x.files) & set(y.files))} arrays compared")
    return out


def _rows(p: Path) -> list[dict]:
    if p.suffix == ".json":
        return json.loads(p.read_text())
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def records(a: Path, b: Path) -> list[str]:
    x, y = _rows(a), _rows(b)
    if len(x) != len(y):
        return [f"{len(x)} vs {len(y)} records"]
    cols = [k for k in x[0] if k in y[0]]
    print(f"{len(x)} records x {len(cols)} common columns compared; only in one: "
          f"{sorted(set(x[0]) ^ set(y[0])) or 'none'}")
    diffs = [(i, k) for i, (r, s) in enumerate(zip(x, y)) for k in cols if r[k] != s[k]]
    per_col = Counter(k for _, k in diffs)
    print(f"{len(x) - len({i for i, _ in diffs})} of {len(x)} records identical; records differing per column: "
          + (", ".join(f"{k} {n}" for k, n in per_col.most_common()) or "none"))
    return [f"record {i}, {k}: {x[i][k]!r} vs {y[i][k]!r}" for i, k in diffs]


def main(a: str, b: str) -> int:
    pa, pb = Path(a), Path(b)
    diffs = records(pa, pb) if pa.suffix in (".csv", ".json") else traces(pa, pb)
    print("\n".join(diffs) if diffs else "identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
