"""`neurojax train-classifier`: generate DVS socket sequences, train the SCNN, save the fixed-point weights."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, default=None, help="classifier TOML (default configs/classifier.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config values, e.g. --set data.bins=20 train.lr=5e-4")
    p.add_argument("--seed", type=int, default=None,
                   help="training seed: scenes, init, batch order (default: the config's train.seed)")
    p.add_argument("--epochs", type=int, default=None, help="epochs (default from the config)")
    p.add_argument("--n-train", type=int, default=None,
                   help="training samples, 4 per scene (default: the config's train.n_train)")
    p.add_argument("--cache", type=Path, default=None, help="folder to memoise generated scenes in")
    p.add_argument("--out", type=Path, default=None,
                   help="weights .npz to write (default: classifier.npz in the working directory; the shipped "
                        "weights are never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")


def main(args) -> int:
    from neurojax.cli.paths import check_dir, check_file
    from neurojax.experiments.progress import Progress
    from neurojax.experiments.classifier import config as cconfig
    from neurojax.paper.classifier import deploy
    from neurojax.experiments.classifier import train

    sets = list(args.set)
    for key, val in (("train.seed", args.seed), ("train.epochs", args.epochs), ("train.n_train", args.n_train)):
        if val is not None:
            sets.append(f"{key}={val}")
    if args.cache is not None:
        check_dir(args.cache, flag="--cache")
        sets.append(f"train.cache_dir={json.dumps(str(args.cache))}")
    cfg = cconfig.load_config(args.config, sets)
    out = check_file(output_path(args.out), args.overwrite)
    print(f"weights will be written to {out}", flush=True)
    t0 = time.time()
    with Progress(-(-cfg.train.n_train // 4), "scenes", "train-classifier: sensing") as bar:
        x, y = train.make_train_data(cfg, on_chunk=bar.update)
    t_data = time.time() - t0
    print(f"generated {len(x)} training samples ({x.shape[1]} bins) in {t_data:.0f} s", flush=True)
    saved: list[int] = []
    epochs = Progress(cfg.train.epochs, "epochs", "train-classifier: training")

    def save(params, hist):
        meta = _meta(cfg, sets, len(x), t_data, hist)
        deploy.save(deploy.export(params, cfg.model, meta), out)
        saved.append(len(hist))
        epochs.update()

    try:
        with epochs:
            params, hist = train.train(cfg, x, y, log=epochs.print, on_epoch=save)
    except KeyboardInterrupt:
        kept = (f"epoch {saved[-1]} of {cfg.train.epochs} is saved in {out}" if saved
                else "no epoch finished, nothing saved")
        raise KeyboardInterrupt(f"interrupted: {kept}") from None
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
