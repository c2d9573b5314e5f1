"""`neurojax harvest`: closed-loop trials (or home-pose runs) on development seeds, recording what the
classifier receives, labelled."""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(p) -> None:
    from neurojax.cli.trials import add_trial_arguments
    add_trial_arguments(p, Path("runs/harvest"))
    p.add_argument("--max-px", type=float, default=8.0,
                   help="a step's label is the socket whose projected centre lies within this many field pixels "
                        "of the selective peak's centroid (closed-loop trials; home-pose runs label by the socket "
                        "region holding most selective spikes, as their timeline does)")
    p.add_argument("--home", action="store_true",
                   help="home-pose runs instead of closed-loop trials: --n seeds, each run once per target "
                        "(--target random: all four), the full rig of the pipeline config's run.scene")
    p.add_argument("--steps", type=int, default=400, help="with --home: steps of 20 ms per run")


def main(args) -> int:
    from neurojax.experiments.classifier import harvest
    from neurojax.experiments.seeds import check_development_seeds
    from neurojax.sweeps import store as sweep

    if not args.max_px > 0:
        raise ValueError(f"--max-px {args.max_px}: allowed > 0 (field pixels)")
    check_development_seeds(range(args.seed, args.seed + max(args.n, 1)), "harvest")
    run_chunk, items, meta, prov = (_home if args.home else _closed_loop)(args)
    sweep.run_sweep(run_chunk, items, args.out, chunk_size=args.chunk, resume=args.resume, key_fields=("trial",),
                    meta=meta, provenance=prov, allow_provenance_change=args.allow_provenance_change,
                    unit="seeds" if args.home else "trials")
    views = harvest.load([args.out])
    path = harvest.write_summary(args.out, views, {"meta": meta, "provenance": prov})
    s = harvest.summary(views)
    print(f"{s['views']} labelled views from {s['trials']} {'seeds' if args.home else 'trials'}: "
          + ", ".join(f"{k} {v}" for k, v in s["views_per_socket"].items()))
    print(f"wrote {args.out / 'records.csv'}, {args.out / 'parts'}/, {path}", file=sys.stderr)
    return 0


def _closed_loop(args):
    from neurojax.experiments.classifier import harvest
    from neurojax.experiments.trials import build_env, make_items, provenance
    from neurojax.cli.trials import config_from_args
    from neurojax.sweeps import store as sweep

    cfg = config_from_args(args)
    prov = provenance(cfg, args.set)
    sweep.check_resumable(args.out, args.resume, prov, args.allow_provenance_change)
    env, info = build_env(cfg)
    items = make_items(args.n, args.target, args.seed, env.pipe.classes)
    meta = {"config": str(args.config), "robot_config": str(args.robot_config), "time_limit_s": args.time_limit,
            "max_px": args.max_px, "numerics": env.pipe.net.spec.numerics, **info}
    return harvest.chunk_runner(env, args.out, max_px=args.max_px), items, meta, prov


def _home(args):
    from neurojax.experiments import provenance
    from neurojax.experiments.classifier import harvest
    from neurojax.experiments.home_pose import load_rig
    from neurojax.experiments.trials import Overrides
    from neurojax.paper import load_config
    from neurojax.paper.config import CLASSES
    from neurojax.sweeps import store as sweep

    if args.steps < 1:
        raise ValueError(f"--steps {args.steps}: allowed >= 1")
    if args.target != "random" and args.target not in CLASSES:
        raise ValueError(f"--target {args.target!r}: allowed random (all four) or one of {', '.join(CLASSES)}")
    sets = Overrides.route(args.set)
    if sets.robot:
        raise ValueError(f"--home runs hold the arm at rest: robot overrides {', '.join(sets.robot)} do not apply")
    cfg = load_config(args.config, list(sets.pipeline))
    prov = provenance.home_run(cfg, args.config, args.set)
    sweep.check_resumable(args.out, args.resume, prov, args.allow_provenance_change)
    targets = list(CLASSES) if args.target == "random" else [args.target]
    items = [{"trial": k, "seed": args.seed + k} for k in range(args.n)]
    meta = {"config": str(args.config), "home": True, "steps": args.steps, "targets": targets,
            "numerics": args.numerics or cfg.run.numerics, "scene": cfg.run.scene}
    rig = load_rig(cfg.run.scene, list(sets.rig))
    return harvest.home_chunk_runner(cfg, rig, args.out, args.steps, targets, args.numerics), items, meta, prov
