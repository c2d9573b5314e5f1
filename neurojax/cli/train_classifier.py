"""`neurojax train-classifier`: generate DVS socket sequences, train the SCNN, save the fixed-point weights."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None, help="classifier TOML (default configs/classifier.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set data.bins=20 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="training seed (scenes, init, batch order)")
    p.add_argument("--epochs", type=int, default=None, help="epochs (default from the config)")
    p.add_argument("--n-train", type=int, default=None, help="training samples, 4 per scene")
    p.add_argument("--cache", type=Path, default=None, help="folder to memoise generated scenes in")
    p.add_argument("--out", type=Path, default=None,
                   help="weights .npz to write (default: classifier.npz in the working directory; the shipped weights are never overwritten)")


def main(args) -> int:
    from neurojax.experiments.classifier import config as cconfig
    from neurojax.paper.classifier import deploy
    from neurojax.experiments.classifier import train

    sets = list(args.set)
    for key, val in (("train.seed", args.seed), ("train.epochs", args.epochs), ("train.n_train", args.n_train)):
        if val is not None:
            sets.append(f"{key}={val}")
    if args.cache is not None:
        sets.append(f'train.cache_dir="{args.cache}"')
    cfg = cconfig.load_config(args.config, sets)
    out = output_path(args.out)
    print(f"weights will be written to {out}", flush=True)
    t0 = time.time()
    x, y = train.make_train_data(cfg)
    t_data = time.time() - t0
    print(f"generated {len(x)} training samples ({x.shape[1]} bins) in {t_data:.0f} s", flush=True)

    def save(params, hist):
        meta = _meta(cfg, sets, len(x), t_data, hist)
        deploy.save(deploy.export(params, cfg.model, meta), out)

    params, hist = train.train(cfg, x, y, log=lambda s: print(s, flush=True), on_epoch=save)
    weights = deploy.load_weights(out)
    print(f"vth (per-layer scales): {list(weights.vth)}")
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB)")
    print(json.dumps({"train_acc_last_epoch": hist[-1]["train_acc"]}))
    return 0


def output_path(out: Path | None) -> Path:
    """Where the weights go: `--out`, else classifier.npz in the working directory (never the package)."""
    return (out or Path("classifier.npz")).resolve()


def _meta(cfg, sets, n_train: int, t_data: float, hist: list) -> dict:
    """Provenance stored in the weights file: the command, overrides, data size and training history."""
    return {"command": "neurojax train-classifier " + " ".join(
                f"--{k.replace('_', '-')} {v}" for k, v in (("seed", cfg.train.seed), ("epochs", cfg.train.epochs),
                                                             ("n_train", cfg.train.n_train))),
            "overrides": sets, "seed": cfg.train.seed, "epochs": cfg.train.epochs, "n_train": n_train,
            "bins": cfg.data.bins, "data_seconds": t_data, "train_seconds": sum(h["seconds"] for h in hist),
            "epochs_done": len(hist), "history": hist}
