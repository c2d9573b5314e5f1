"""Held-out accuracy of the deployed classifier split by gating artefact (where its errors come from).

Usage: python benchmarks/classifier_errors.py [--seed 0] [--weights W.npz] [--cache DIR] [--set KEY=VALUE] [--png P]
Prints one JSON object: accuracy (fixed point) overall, per gate kind (disc / box / none / the
pipeline-like dense box), with and without the gated-LIF smearing, per dense-box half-size, and
for the flat sockets (hdmi, displayport) alone. --png draws flat-socket crops: 8 errors with the
pipeline-like box, 4 correct with it, 4 correct without (docs/img/classifier_dense_errors.png).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from neurojax.experiments.classifier import config, train
from neurojax.paper.classifier import deploy  # noqa: E402
from neurojax.experiments.classifier import data as cdata  # noqa: E402
from robot.socketboard import SOCKETS  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="held-out seed")
    ap.add_argument("--weights", type=Path, default=None, help="default: the shipped weights")
    ap.add_argument("--cache", type=Path, default=None, help="folder memoising the sensed scenes")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--png", type=Path, default=None, help="draw example flat-socket crops here")
    a = ap.parse_args()
    sets = [f"eval.seed={a.seed}"] + a.set + ([f'train.cache_dir="{a.cache}"'] if a.cache else [])
    cfg = config.load_config(None, sets)
    x, y = train.make_test_data(cfg)
    pred, _ = deploy.classify_batch(x, a.weights, cfg.eval.batch)
    ok = pred == y
    arts = [cdata.draw_artefacts(cfg.data, int(s), k, x.shape[1:]) for s in train.eval_seeds(cfg) for k in range(4)]
    arts = arts[:len(x)]
    gate = np.array(["dense" if not math.isnan(t.dense_half) else t.clip for t in arts])
    lif = np.array([t.gated_lif for t in arts])
    half = np.array([t.dense_half for t in arts])
    flat = np.isin(y, [SOCKETS.index("hdmi"), SOCKETS.index("displayport")])

    def acc(sel):
        return {"all": round(float(ok[sel].mean()), 4) if sel.any() else None, "n": int(sel.sum()),
                "hdmi_dp": round(float(ok[sel & flat].mean()), 4) if (sel & flat).any() else None}

    out = {"seed": cfg.eval.seed, "n": int(len(x)), "overall": acc(np.ones(len(x), bool)),
           "gate": {g: acc(gate == g) for g in ("none", "disc", "box", "dense")},
           "not_dense": acc(gate != "dense"),
           "gated_lif": {str(v): acc(lif == v) for v in (False, True)},
           "dense_half_px": {f"[{lo},{lo + 1})": acc((half >= lo) & (half < lo + 1))
                             for lo in range(int(cfg.data.dense_min), int(math.ceil(cfg.data.dense_max)))}}
    print(json.dumps(out, indent=1))
    if a.png:
        dense = gate == "dense"
        picks = [np.flatnonzero(m & flat)[:k] for m, k in ((dense & ~ok, 8), (dense & ok, 4), (~dense & ok, 4))]
        draw(a.png, x, y, pred, arts, np.concatenate(picks))


def draw(path: Path, x, y, pred, arts, idx) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    short = {"displayport": "dp", "ethernet": "eth"}
    name = [short.get(k, k) for k in SOCKETS]
    fig, axs = plt.subplots(2, 8, figsize=(16, 5.0))
    for ax in axs.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    for ax, i in zip(axs.flat, idx):
        ax.imshow(x[i].sum(0), cmap="magma")
        t = arts[i]
        tag = f"dense h={t.dense_half:.1f}" if not math.isnan(t.dense_half) else t.clip
        ax.set_title(f"{name[y[i]]}->{name[pred[i]]} {tag}", fontsize=8, color="red" if pred[i] != y[i] else "black")
    fig.suptitle("held-out hdmi/displayport crops (events summed over the bins): errors with the pipeline-like box "
                 "(red), correct with it, correct without", fontsize=9)
    fig.tight_layout(h_pad=2.0)
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
