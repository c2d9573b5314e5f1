"""How the trials of a result folder fail, from its records.csv: the figures docs/pipeline.md,
docs/classifier.md and docs/reproduction.md quote beside `neurojax report`.

Usage: python benchmarks/failure_modes.py RUN_DIR [RUN_DIR ...]
Prints, per folder: the y landing error of the contacts on the target socket (mean for the sockets
at +y and at -y, sd of all), the actor's spikes per trial, the trials without contact per target
(with how many of them settled a peak on the target and how many had the target answered), and
the contacts on a wrong socket per (target, touched socket) with the read-out's last answer.
"""
from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import numpy as np
import pandas as pd

from robot import camera, socketboard


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("runs", nargs="+", type=Path)
    centres = socketboard.socket_centres(camera.load_rig().scene) * 1e3
    for run in ap.parse_args().runs:
        r = pd.read_csv(run / "records.csv")
        answers = r.classifications.map(json.loads)
        visited = r.visited.map(json.loads)
        print(f"{run}: {len(r)} trials")
        on = r[r.contact & (r.contact_socket == r.target)]
        i = np.array([socketboard.SOCKETS.index(t) for t in on.target], int)
        dy = on.contact_y_mm.to_numpy() - centres[i, 1]
        up = centres[i, 1] > 0
        if up.any() and (~up).any():
            print(f"  y error on the target socket: {dy[up].mean():+.1f} mm at +y (n {up.sum()}), "
                  f"{dy[~up].mean():+.1f} mm at -y (n {(~up).sum()}), sd {dy.std():.1f} mm")
        print(f"  actor spikes per trial: {r.spike_counts.map(lambda s: json.loads(s)['actor']).mean():.0f}")
        for target, g in r[~r.contact].groupby("target"):
            seen = sum(target in v for v in visited[g.index])
            said = sum(target in a for a in answers[g.index])
            print(f"  no contact, {target}: {len(g)} (peak settled on it in {seen}, answered in {said})")
        wrong = r[r.contact & (r.contact_socket != r.target)]
        pairs = collections.Counter((t, s, a[-1] if a else None) for t, s, a in
                                    zip(wrong.target, wrong.contact_socket.fillna("none"), answers[wrong.index]))
        for (t, s, last), n in sorted(pairs.items(), key=lambda kv: -kv[1]):
            print(f"  wrong socket: target {t} touched {s}, last answer {last}: {n}")


if __name__ == "__main__":
    main()
