"""`neurojax eval-classifier --out DIR`: held-out accuracy of the deployed fixed-point and the float classifier."""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="folder for summary.json and confusion.png")
    p.add_argument("--config", type=Path, default=None, help="classifier TOML (default configs/classifier.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    p.add_argument("--weights", type=Path, default=None, help="weights .npz (default the shipped one)")
    p.add_argument("--seed", type=int, default=None, help="held-out seed (scene seeds 1e8 + seed * 1e6 + i)")
    p.add_argument("--n-test", type=int, default=None, help="held-out samples, 4 per scene")
    p.add_argument("--cache", type=Path, default=None, help="folder to memoise generated scenes in")


def _confusion_png(path: Path, conf, names, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 3.8), dpi=120)
    ax.imshow(conf, cmap="Blues")
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, str(conf[i][j]), ha="center", va="center",
                    color="white" if conf[i][j] > max(map(max, conf)) / 2 else "black")
    ax.set_xticks(range(len(names)), names, rotation=30)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("predicted (fixed-point network)")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(args) -> int:
    import dataclasses
    import time

    import numpy as np

    from neurojax.experiments.classifier import config as cconfig
    from neurojax.paper.classifier import deploy
    from neurojax.experiments.classifier import train
    from robot.socketboard import SOCKETS

    sets = list(args.set)
    for key, val in (("eval.seed", args.seed), ("eval.n_test", args.n_test)):
        if val is not None:
            sets.append(f"{key}={val}")
    if args.cache is not None:
        sets.append(f'train.cache_dir="{args.cache}"')
    weights = deploy.load_weights(args.weights)
    cfg = cconfig.load_config(args.config, sets)
    if weights.meta.get("bins") and weights.meta["bins"] != cfg.data.bins:
        print(f"note: weights were trained with {weights.meta['bins']} bins, evaluating with {cfg.data.bins}")
    t0 = time.time()
    x, y = train.make_test_data(cfg)
    t_data = time.time() - t0
    t0 = time.time()
    pred_fixed, counts_fixed = deploy.classify_batch(x, args.weights, cfg.eval.batch)
    t_fixed = time.time() - t0
    fcfg = dataclasses.replace(weights.model, quant_aware=False)
    fcfg_all = dataclasses.replace(cfg, model=fcfg)
    counts_float = train.predict_float(fcfg_all, deploy.float_params(weights), x)
    pred_float = np.argmax(counts_float, 1)
    k = len(SOCKETS)
    conf = np.zeros((k, k), np.int64)
    np.add.at(conf, (y, pred_fixed), 1)
    win = counts_fixed[np.arange(len(x)), pred_fixed]
    steps = cfg.data.bins + deploy.LATENCY
    summary = {
        "accuracy_fixed": float(np.mean(pred_fixed == y)),
        "accuracy_float": float(np.mean(pred_float == y)),
        "confusion": conf.tolist(),
        "classes": list(SOCKETS),
        "n_test": int(len(x)), "bins": cfg.data.bins, "steps_run": steps, "latency_steps": deploy.LATENCY,
        "fixed_float_agreement": float(np.mean(pred_fixed == pred_float)),
        "winner_spikes_mean": float(win.mean()), "winner_spikes_min": int(win.min()),
        "winner_spike_rate_per_bin": float(win.mean() / cfg.data.bins),
        "no_output_spike_fraction": float(np.mean(counts_fixed.sum(1) == 0)),
        "winner_silent_fraction": float(np.mean(win == 0)),
        "ties_fraction": float(np.mean(np.sort(counts_fixed, 1)[:, -1] == np.sort(counts_fixed, 1)[:, -2])),
        "mean_counts_fixed": counts_fixed.mean(0).tolist(),
        "held_out_seed": cfg.eval.seed, "weights": str(args.weights or deploy.DEFAULT_PATH),
        "weights_meta": {k2: v for k2, v in weights.meta.items() if k2 != "history"},
        "seconds": {"data": t_data, "fixed_network": t_fixed},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _confusion_png(args.out / "confusion.png", conf.tolist(), SOCKETS,
                   f"held-out n={len(x)}, fixed acc {summary['accuracy_fixed']:.3f}")
    print(f"accuracy fixed {summary['accuracy_fixed']:.4f}  float {summary['accuracy_float']:.4f}  "
          f"(n = {len(x)}); winner spikes {summary['winner_spikes_mean']:.1f} per {cfg.data.bins} bins")
    print(f"wrote {args.out}/summary.json, confusion.png")
    return 0
