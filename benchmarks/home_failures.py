"""What the failed home-pose runs of a `neurojax reproduce` fixed.json did, and, given a second file of the
same seeds and targets, the runs each won against the other (exact McNemar p).

    python benchmarks/home_failures.py docs/results/classifier_inloop/home_seeds0/fixed.json
    python benchmarks/home_failures.py A/fixed.json B/fixed.json
"""
from __future__ import annotations

import json
import sys
from collections import Counter

from neurojax.experiments.reproduce import reached
from neurojax.sweeps.report import mcnemar_p


def kind(r: dict) -> str:
    """A failed run by whether the CoS fired and where the last peak is."""
    cos = "CoS" if r["cos_step"] is not None else "no CoS"
    where = "on the target" if r["final_selection"] == r["target"] else "on another socket"
    return f"{cos}, last peak {where}"


def failures(rows: list[dict]) -> None:
    bad = [r for r in rows if not reached(r)]
    print(f"{len(rows) - len(bad)} of {len(rows)} runs reached the target; the {len(bad)} others:")
    for r in bad:
        print(f"  seed {r['seed']} {r['target']}: last peak {r['final_selection']}, visited {r['visited']}, "
              f"{r['n_cod']} CoD, CoS at {r['cos_step']}")
    for (k, final), n in sorted(Counter((kind(r), r["final_selection"]) for r in bad).items()):
        print(f"  {n:3d}  {k} ({final})")


def paired(a: list[dict], b: list[dict]) -> None:
    key = lambda r: (r["seed"], r["target"])  # noqa: E731
    ra, rb = {key(r): reached(r) for r in a}, {key(r): reached(r) for r in b}
    if ra.keys() != rb.keys():
        sys.exit("the two files hold different runs (seed, target)")
    won = sum(rb[k] and not ra[k] for k in ra)
    lost = sum(ra[k] and not rb[k] for k in ra)
    print(f"A {sum(ra.values())}, B {sum(rb.values())} of {len(ra)}; B won {won}, lost {lost}, "
          f"exact McNemar p = {mcnemar_p(won, lost):.2f}")


def main(argv: list[str]) -> None:
    if len(argv) not in (1, 2):
        sys.exit(__doc__)
    rows = [json.load(open(p)) for p in argv]
    failures(rows[-1])
    if len(rows) == 2:
        paired(*rows)


if __name__ == "__main__":
    main(sys.argv[1:])
