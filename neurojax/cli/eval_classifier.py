"""`neurojax eval-classifier --out DIR`: held-out accuracy of the deployed fixed-point and the float classifier."""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="folder for summary.json and confusion.png")
    p.add_argument("--config", type=Path, default=None, help="classifier TOML (default configs/classifier.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config values, e.g. --set data.bins=20 eval.batch=64")
    p.add_argument("--weights", type=Path, default=None, help="weights .npz (default the shipped one)")
    p.add_argument("--seed", type=int, default=None,
                   help="held-out seed, scene seeds 1e8 + seed * 1e6 + i (default: the config's eval.seed)")
    p.add_argument("--n-test", type=int, default=None,
                   help="held-out samples, 4 per scene (default: the config's eval.n_test)")
    p.add_argument("--cache", type=Path, default=None, help="folder to memoise generated scenes in")
    p.add_argument("--harvest", type=Path, nargs="+", default=None, metavar="DIR",
                   help="score on the in-loop windows of `neurojax harvest` folders instead of generated scenes")
    p.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")


OUTPUTS = ("summary.json", "confusion.png")


def _in_slices(f, x, size: int, bar) -> list:
    """f on x in slices of `size` samples, each slice counted on `bar`. `size` is a multiple of f's
    batch, so each batch holds the same samples as one call on all of x."""
    parts = []
    for i in range(0, len(x), size):
        parts.append(f(x[i:i + size]))
        bar.update(len(x[i:i + size]))
    return parts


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

    from neurojax.cli.paths import check_dir
    from neurojax.experiments.progress import Progress
    from neurojax.experiments.classifier import config as cconfig
    from neurojax.paper.classifier import deploy
    from neurojax.experiments.classifier import train
    from robot.socketboard import SOCKETS

    sets = list(args.set)
    for key, val in (("eval.seed", args.seed), ("eval.n_test", args.n_test)):
        if val is not None:
            sets.append(f"{key}={val}")
    if args.cache is not None:
        check_dir(args.cache, flag="--cache")
        sets.append(f"train.cache_dir={json.dumps(str(args.cache))}")
    weights = deploy.load_weights(args.weights)
    cfg = cconfig.load_config(args.config, sets)
    check_dir(args.out, OUTPUTS, args.overwrite)
    if weights.meta.get("bins") and weights.meta["bins"] != cfg.data.bins:
        print(f"note: weights were trained with {weights.meta['bins']} bins, evaluating with {cfg.data.bins}")
    t0 = time.time()
    if args.harvest:
        from neurojax.experiments.classifier import harvest
        x, y, _ = harvest.windows(harvest.load(args.harvest), cfg.data.bins)
        if not len(x):
            raise ValueError(f"{', '.join(map(str, args.harvest))}: no harvested windows of {cfg.data.bins} steps")
    else:
        with Progress(len(train.eval_seeds(cfg)), "scenes", "eval-classifier: sensing") as bar:
            x, y = train.make_test_data(cfg, on_chunk=bar.update)
    t_data = time.time() - t0
    t0 = time.time()
    with Progress(len(x), "samples", "eval-classifier: fixed-point network") as bar:
        parts = _in_slices(lambda xs: deploy.classify_batch(xs, args.weights, cfg.eval.batch), x,
                           4 * cfg.eval.batch, bar)
    pred_fixed = np.concatenate([p for p, _ in parts])
    counts_fixed = np.concatenate([c for _, c in parts])
    t_fixed = time.time() - t0
    fcfg = dataclasses.replace(weights.model, quant_aware=False)
    fcfg_all = dataclasses.replace(cfg, model=fcfg)
    fparams = deploy.float_params(weights)
    with Progress(len(x), "samples", "eval-classifier: float network") as bar:
        counts_float = np.concatenate(_in_slices(lambda xs: train.predict_float(fcfg_all, fparams, xs), x, 256, bar))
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
        "held_out": ({"harvest": [str(h) for h in args.harvest]} if args.harvest else {"seed": cfg.eval.seed}),
        "weights": str(args.weights or deploy.DEFAULT_PATH),
        "weights_meta": {k2: v for k2, v in weights.meta.items() if k2 != "history"},
        "seconds": {"data": t_data, "fixed_network": t_fixed},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _confusion_png(args.out / "confusion.png", conf.tolist(), SOCKETS,
                   f"{'in-loop' if args.harvest else 'held-out'} n={len(x)}, fixed acc {summary['accuracy_fixed']:.3f}")
    print(f"accuracy fixed {summary['accuracy_fixed']:.4f}  float {summary['accuracy_float']:.4f}  "
          f"(n = {len(x)}); winner spikes {summary['winner_spikes_mean']:.1f} per {cfg.data.bins} bins")
    print(f"outputs in {args.out}: {', '.join(OUTPUTS)}")
    return 0
