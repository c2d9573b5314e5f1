"""`neurojax train-classifier`: generate DVS socket sequences, train the SCNN, save the fixed-point weights."""
from __future__ import annotations

import argparse
import dataclasses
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
    p.add_argument("--harvest", type=Path, nargs="+", default=None, metavar="DIR",
                   help="train on in-loop views from `neurojax harvest` folders (windows of data.bins steps) "
                        "instead of generated scenes; the weights kept are the epoch best on the validation split")
    p.add_argument("--val-fraction", type=float, default=0.2,
                   help="with --harvest: the share of each folder's harvested trials (its last seeds) held out "
                        "for choosing the epoch")
    p.add_argument("--synthetic", type=int, default=0, metavar="N",
                   help="with --harvest: mix in N generated samples (the config's scenes) with the harvested ones")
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
    x_val = y_val = None
    if args.harvest:
        x, y, x_val, y_val, note = harvested_data(cfg, args.harvest, args.val_fraction, args.synthetic)
        print(note, flush=True)
    else:
        with Progress(-(-cfg.train.n_train // 4), "scenes", "train-classifier: sensing") as bar:
            x, y = train.make_train_data(cfg, on_chunk=bar.update)
    t_data = time.time() - t0
    print(f"{len(x)} training samples ({x.shape[1]} bins) in {t_data:.0f} s", flush=True)
    saved: list[int] = []
    best = {"val_acc": -1.0, "epoch": 0}
    epochs = Progress(cfg.train.epochs, "epochs", "train-classifier: training")

    def save(params, hist):
        if x_val is not None and len(x_val):
            acc = float((train.predict_float(cfg, params, x_val).argmax(1) == y_val).mean())
            hist[-1]["val_acc"] = acc
            epochs.print(f"  validation accuracy {acc:.3f} on {len(x_val)} harvested windows")
            if acc <= best["val_acc"]:
                epochs.update()
                return
            best.update(val_acc=acc, epoch=len(hist))
        meta = _meta(cfg, sets, len(x), t_data, hist)
        meta.update(harvest=[str(h) for h in args.harvest or []], best=best if x_val is not None else None)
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
    if x_val is not None:
        print(f"kept epoch {best['epoch']}: validation accuracy {best['val_acc']:.3f}")
    weights = deploy.load_weights(out)
    print(f"vth (per-layer scales): {list(weights.vth)}")
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB)")
    print(json.dumps({"train_acc_last_epoch": hist[-1]["train_acc"]}))
    return 0


def harvested_data(cfg, folders, val_fraction: float, synthetic: int):
    """Training and validation windows of harvested views (split by trial seed), plus generated samples."""
    import numpy as np
    from neurojax.experiments.classifier import harvest, train
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"--val-fraction {val_fraction}: allowed 0 <= f < 1")
    x, y, seeds, val = harvest.folder_windows(folders, cfg.data.bins, val_fraction)
    if not len(x):
        raise ValueError(f"{', '.join(map(str, folders))}: no harvested windows of {cfg.data.bins} steps")
    note = (f"harvested windows: {int((~val).sum())} for training, {int(val.sum())} for validation "
            f"(trial seeds {seeds.min()}..{seeds.max()})")
    xt, yt = x[~val], y[~val]
    if synthetic:
        xs, ys = train.make_train_data(dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, n_train=synthetic)))
        xt, yt = np.concatenate([xt, xs]), np.concatenate([yt, ys])
        note += f"; {len(xs)} generated samples mixed in"
    return xt, yt, x[val], y[val], note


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
