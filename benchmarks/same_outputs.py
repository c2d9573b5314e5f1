"""Are two runs' outputs the same? Compares two `neurojax run` traces.npz files array by array, or two
`neurojax trials` records.csv files cell by cell on the columns both have (e.g. code before and after a
change). Prints what differs; exit code 1 if anything does.

    python benchmarks/same_outputs.py runs/before/usb/traces.npz runs/after/usb/traces.npz
    python benchmarks/same_outputs.py runs/before/tr16/records.csv runs/after/tr16/records.csv
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np


def traces(a: Path, b: Path) -> list[str]:
    x, y = np.load(a), np.load(b)
    out = [f"{k}: only in one file" for k in sorted(set(x.files) ^ set(y.files))]
    out += [f"{k}: differs" for k in sorted(set(x.files) & set(y.files)) if not np.array_equal(x[k], y[k])]
    print(f"{len(set(x.files) & set(y.files))} arrays compared")
    return out


def records(a: Path, b: Path) -> list[str]:
    x, y = (list(csv.DictReader(open(p, newline=""))) for p in (a, b))
    if len(x) != len(y):
        return [f"{len(x)} vs {len(y)} records"]
    cols = [k for k in x[0] if k in y[0]]
    print(f"{len(x)} records x {len(cols)} common columns compared; only in one: "
          f"{sorted(set(x[0]) ^ set(y[0])) or 'none'}")
    return [f"record {i}, {k}: {r[k]!r} vs {s[k]!r}" for i, (r, s) in enumerate(zip(x, y)) for k in cols if r[k] != s[k]]


def main(a: str, b: str) -> int:
    pa, pb = Path(a), Path(b)
    diffs = records(pa, pb) if pa.suffix == ".csv" else traces(pa, pb)
    print("\n".join(diffs) if diffs else "identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
