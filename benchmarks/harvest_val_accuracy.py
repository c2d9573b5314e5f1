"""Accuracy of classifier weights on the validation split of harvested windows (the split
`neurojax train-classifier --harvest --val-fraction F` holds out of each folder), overall and per socket.

    python benchmarks/harvest_val_accuracy.py docs/results/harvest_cpu_seeds0 [HARVEST ...] --weights W.npz [W2.npz ...] [--bins 8] [--val-fraction 0.2]
"""
import argparse

import numpy as np

from neurojax.experiments.classifier import harvest
from neurojax.paper.classifier import deploy
from robot.socketboard import SOCKETS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("harvest", nargs="+")
    p.add_argument("--weights", nargs="+", required=True)
    p.add_argument("--bins", type=int, default=8)
    p.add_argument("--val-fraction", type=float, default=0.2)
    a = p.parse_args()
    x, y, s, val = harvest.folder_windows(a.harvest, a.bins, a.val_fraction)
    print(f"{int(val.sum())} validation windows, trial seeds {s[val].min()}..{s[val].max()}, "
          f"per socket {dict(zip(SOCKETS, np.bincount(y[val], minlength=len(SOCKETS)).tolist()))}")
    for w in a.weights:
        pred, _ = deploy.classify_batch(x[val], w)
        per = {c: round(float(np.mean(pred[y[val] == k] == k)), 3) for k, c in enumerate(SOCKETS) if (y[val] == k).any()}
        print(f"{w}: {np.mean(pred == y[val]):.3f}  {per}")


if __name__ == "__main__":
    main()
