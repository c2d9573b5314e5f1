"""`neurojax train-insertion-actor`: train the spiking insertion actor on recorded landing points, save its weights."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("records", type=Path, nargs="+",
                   help="records.csv of development-seed trials (`neurojax trials`): their servo successes' first "
                        "contacts are the landing points the search is trained on")
    p.add_argument("--config", type=Path, default=None, help="actor TOML (default configs/insertion_actor.toml)")
    p.add_argument("--robot-config", type=Path, default=None,
                   help="robot TOML whose [insertion] admittance the z output fits (default configs/robot.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config values, e.g. --set train.iterations=200 model.hidden=[32,32]")
    p.add_argument("--out", type=Path, default=None,
                   help="weights .npz to write (default: insertion_actor.npz in the working directory; the "
                        "shipped weights are never overwritten)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")


def main(args) -> int:
    from neurojax.cli.paths import check_file
    from neurojax.experiments import insertion_training as T
    from neurojax.paper import insertion_actor as ia
    from robot import arm as rarm
    from robot import camera, socketboard

    for r in args.records:
        if not r.is_file():
            raise FileNotFoundError(f"records {r} not found (a records.csv of `neurojax trials`)")
    cfg = T.load_config(args.config, args.set)
    robot_cfg = rarm.load_config(args.robot_config, ["insertion.enabled=true"])
    out = check_file((args.out or Path("insertion_actor.npz")).resolve(), args.overwrite)
    centres = socketboard.socket_centres(camera.load_rig().scene) * 1e3
    targets, offsets = T.landing_offsets(args.records, centres)
    print(f"{len(targets)} landing points from {len(args.records)} records file(s); weights will be written "
          f"to {out}", flush=True)
    t0 = time.time()
    params, hist = T.train(cfg, robot_cfg.insertion, targets, offsets, log=lambda s: print(s, flush=True))
    meta = {"command": "neurojax train-insertion-actor " + " ".join(map(str, args.records)),
            "overrides": list(args.set), "records": [str(r) for r in args.records], "landings": int(len(targets)),
            "train_seconds": time.time() - t0, "final": _finite(hist[-1]),
            "history": [_finite(h) for h in hist[::max(1, len(hist) // 50)]]}
    ia.save(ia.export(params, cfg.model, meta), out)
    w = ia.load_weights(out)
    print(f"vth (per-layer scales): {list(w.vth)}; wrote {out} ({out.stat().st_size / 1024:.0f} KiB)")
    print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in _finite(hist[-1]).items()}))
    return 0


def _finite(row: dict) -> dict:
    """A history row without its NaN entries (the metrics a training phase does not compute)."""
    return {k: v for k, v in row.items() if not (isinstance(v, float) and v != v)}
