"""`neurojax train-insertion-actor`: train the spiking insertion actor on recorded landing points, save its weights.

Without `--es` the actor is trained on the kinematic model of the search (experiments/insertion_training.py);
with it, the `--init` weights are fine-tuned by evolution strategies on insertion episodes in the physics
from the same landings (experiments/insertion_es.py): batched MJX episodes (`--backend mjx`, the default
with a GPU) or the native loop (`--backend native`), with a checkpoint after every generation (`--resume`
goes on from it).
"""
from __future__ import annotations

import argparse
import dataclasses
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
    p.add_argument("--es", action="store_true",
                   help="fine-tune --init by evolution strategies on insertion episodes in the physics ([es] of the config)")
    p.add_argument("--backend", choices=("auto", "mjx", "native"), default="auto",
                   help="with --es: the episodes' physics (auto: mjx if a GPU is present, else native)")
    p.add_argument("--init", type=Path, default=None, help="with --es: the weights to start from (default the shipped)")
    p.add_argument("--resume", action="store_true",
                   help="with --es: go on from the checkpoint beside --out (OUT.es.msgpack) of an earlier run")


def main(args) -> int:
    from neurojax.cli.paths import check_file
    from neurojax.experiments import insertion_training as T
    from neurojax.paper import insertion_actor as ia
    from robot import arm as rarm
    from robot import camera, socketboard
    from robot.world import ROBOT_SECTIONS

    for r in args.records:
        if not r.is_file():
            raise FileNotFoundError(f"records {r} not found (a records.csv of `neurojax trials`)")
    robot_sets = [s for s in args.set if s.split("=", 1)[0].split(".", 1)[0].strip() in ROBOT_SECTIONS]
    cfg = T.load_config(args.config, [s for s in args.set if s not in robot_sets])
    robot_cfg = rarm.load_config(args.robot_config, ["insertion.enabled=true", *robot_sets])
    out = check_file((args.out or Path("insertion_actor.npz")).resolve(), args.overwrite or args.resume)
    if args.es:
        return _fine_tune(args, cfg, robot_sets, out)
    if args.init or args.resume or args.backend != "auto":
        raise ValueError("--init, --resume and --backend go with --es")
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


def _fine_tune(args, cfg, robot_sets: list[str], out: Path) -> int:
    """--es: evolution strategies from --init on physics episodes of the records' landings."""
    import jax
    from neurojax.experiments import insertion_es as ES
    from neurojax.experiments.provenance import sha256_file
    from neurojax.experiments.trials import pick_backend
    from neurojax.paper import insertion_actor as ia
    from robot import arm as rarm

    init = args.init or ia.DEFAULT_PATH
    w0 = ia.load_weights(init)
    if w0.model != cfg.model:
        raise ValueError(f"--init {init}: its [model] differs from the config's; fine-tune with the same model")
    ckpt = out.with_name(out.name + ".es.msgpack")
    if args.resume and not ckpt.is_file():
        raise FileNotFoundError(f"--resume: no checkpoint {ckpt} (written by an earlier --es run with --out {out})")
    if ckpt.is_file() and not args.resume:
        raise ValueError(f"{ckpt} exists: pass --resume to go on from it, or delete it")
    backend = pick_backend(args.backend)
    sets = ["insertion.enabled=true", *robot_sets]
    arm_n = rarm.make_arm(rarm.load_config(args.robot_config, sets))
    cases = ES.landing_cases(args.records)
    print(f"{len(cases)} landings from {len(args.records)} records file(s), {backend} episodes on {jax.devices()[0]}; "
          f"{cfg.es.generations} generations of {2 * cfg.es.pairs} candidates + the centre; weights will be written "
          f"to {out}, the checkpoint to {ckpt}", flush=True)
    t0 = time.time()
    native, land = ES.landings(arm_n, cases)
    print(f"landings made natively in {time.time() - t0:.0f} s", flush=True)
    if backend == "mjx":
        run = ES.mjx_scores(rarm.make_arm(rarm.load_config(args.robot_config, [*sets, 'backend="mjx"'])), cfg.model, cfg.es)
    else:
        run = ES.native_scores(arm_n, cfg.model, cfg.es, native)
    params = ia.float_params(w0)
    state = ES.load_checkpoint(ckpt, ES.initial_state(params, cfg.es)) if args.resume else None
    meta = {"command": "neurojax train-insertion-actor --es " + " ".join(map(str, args.records)),
            "overrides": list(args.set), "records": [str(r) for r in args.records], "landings": len(cases),
            "backend": backend, "init": str(init), "init_sha256": sha256_file(init), "es": dataclasses.asdict(cfg.es)}

    def keep(st: dict) -> None:
        """After each generation: the checkpoint, and the best centre so far as the weights (a killed run loses
        no finished generation)."""
        ES.save_checkpoint(ckpt, st)
        tmp = out.with_name(out.stem + ".tmp.npz")
        ia.save(ia.export(st["best"], cfg.model, {**meta, "generations_done": st["generation"],
                                                   "best_centre_reward": st["best_reward"], "history": st["history"]}),
                tmp)
        tmp.replace(out)

    state = ES.train(run, arm_n.spec.insertion.max_force, cfg.es, params, land, state,
                     log=lambda s: print(s, flush=True), checkpoint=keep)
    print(f"best centre reward {state['best_reward']:.3f} in {time.time() - t0:.0f} s; wrote {out} "
          f"({out.stat().st_size / 1024:.0f} KiB)")
    return 0


def _finite(row: dict) -> dict:
    """A history row without its NaN entries (the metrics a training phase does not compute)."""
    return {k: v for k, v in row.items() if not (isinstance(v, float) and v != v)}
