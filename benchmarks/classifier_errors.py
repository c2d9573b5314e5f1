"""Held-out accuracy of the deployed classifier split by gating artefact (where its errors come from).

Usage: python benchmarks/classifier_errors.py [--seed 0] [--weights W.npz] [--cache DIR] [--set KEY=VALUE]
Prints one JSON object: accuracy (fixed point) overall, per gate kind (disc / box / none / the
pipeline-like dense box), with and without the gated-LIF smearing, per dense-box half-size, and
for the flat sockets (hdmi, displayport) alone.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from neurojax.classifier import config, deploy, train  # noqa: E402
from neurojax.classifier import data as cdata  # noqa: E402
from robot.socketboard import SOCKETS  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="held-out seed")
    ap.add_argument("--weights", type=Path, default=None, help="default: the shipped weights")
    ap.add_argument("--cache", type=Path, default=None, help="folder memoising the sensed scenes")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    sets = [f"eval.seed={a.seed}"] + a.set + ([f'train.cache_dir="{a.cache}"'] if a.cache else [])
    cfg = config.load_config(None, sets)
    x, y = train.make_test_data(cfg)
    pred, _ = deploy.classify_batch(x, a.weights, cfg.eval.batch)
    ok = pred == y
    seeds = cdata.held_out_seeds(cfg.eval.seed, -(-cfg.eval.n_test // 4))
    arts = [cdata.draw_artefacts(cfg.data, int(s), k, x.shape[1:]) for s in seeds for k in range(4)][:len(x)]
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


if __name__ == "__main__":
    main()
