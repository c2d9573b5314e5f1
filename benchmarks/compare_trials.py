"""Outcome breakdown of `neurojax trials` runs, and a paired comparison of two runs of the same trials.

Usage: python benchmarks/compare_trials.py RUN_A/records.csv [RUN_B/records.csv]
Per run: success by target, outcomes (success / wrong socket / off any socket / no contact), the
offset of the successful contacts, the classifications made in the loop, and success under the stricter rule "the plug's centre inside
the target's painted outline". With two runs, paired over the trials both hold (same trial, seed and
target): trials that succeed in both, only in A, only in B, the exact two-sided McNemar p, and the
trials whose outcome changed.
"""
from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from neurojax.sweeps import store as sweep  # noqa: E402
from robot import camera, socketboard  # noqa: E402


def outcome(r: dict) -> str:
    if r["success"]:
        return "success"
    if not r["contact"]:
        return "no contact"
    return "wrong socket" if r["contact_socket"] else "off any socket"


def describe(name: str, recs: list[dict], outlines_mm: np.ndarray) -> None:
    print(f"{name}: {len(recs)} trials")
    for t in sorted({r["target"] for r in recs}):
        sub = [r for r in recs if r["target"] == t]
        print(f"  {t:12s} {sum(r['success'] for r in sub):3d} / {len(sub):3d}  {dict(Counter(map(outcome, sub)))}")
    ok = [r for r in recs if r["success"]]
    off = np.array([r["offset_mm"] for r in ok], float)
    strict = 0
    for r in ok:
        box = outlines_mm[socketboard.SOCKETS.index(r["target"])]
        p = np.array([r["contact_x_mm"], r["contact_y_mm"]], float)
        strict += bool(((p >= box.min(0)) & (p <= box.max(0))).all())
    print(f"  success {len(ok)} / {len(recs)}; offset of the successful contacts: mean {off.mean():.1f} mm "
          f"({off.min():.1f}-{off.max():.1f})" if ok else "  no successes")
    nc, n = sum(r["n_correct"] for r in recs), sum(r["n_classifications"] for r in recs)
    print(f"  classifications correct: {nc} / {n}" + (f" = {nc / n:.2f}" if n else ""))
    print(f"  plug centre inside the target's painted outline: {strict} / {len(recs)} ({strict / len(recs):.0%})")


def mcnemar_p(b: int, c: int) -> float:
    """Exact two-sided McNemar p for b and c discordant pairs (binomial, p = 1/2)."""
    n, k = b + c, min(b, c)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n) if n else 1.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("records", nargs="+", type=Path, help="one or two records.csv")
    a = ap.parse_args()
    if len(a.records) > 2:
        ap.error("give one or two records.csv files")
    outlines = socketboard.socket_outlines(camera.load_rig().scene) * 1e3
    runs = [{r["trial"]: r for r in sweep.read_records(p)} for p in a.records]
    if len(runs) == 2:
        common = [k for k in runs[0] if k in runs[1]]
        A, B = runs
        if not common or any(A[k]["seed"] != B[k]["seed"] or A[k]["target"] != B[k]["target"] for k in common):
            sys.exit(f"{a.records[0]} and {a.records[1]}: no common trials with the same seed and target")
        runs = [{k: run[k] for k in common} for run in runs]
        print(f"both runs over the {len(common)} trials they share")
    for p, run in zip(a.records, runs):
        describe(str(p), list(run.values()), outlines)
    if len(runs) == 2:
        A, B = runs
        both = sum(A[k]["success"] and B[k]["success"] for k in A)
        only_a = sum(A[k]["success"] and not B[k]["success"] for k in A)
        only_b = sum(B[k]["success"] and not A[k]["success"] for k in A)
        print(f"paired: {both} succeed in both, {only_a} only in A, {only_b} only in B; "
              f"exact McNemar p = {mcnemar_p(only_a, only_b):.3f}")
        for k in A:
            if A[k]["success"] != B[k]["success"]:
                print(f"  trial {k} ({A[k]['target']}): A {outcome(A[k])} -> B {outcome(B[k])} "
                      f"{B[k]['contact_socket'] or ''}")


if __name__ == "__main__":
    main()
