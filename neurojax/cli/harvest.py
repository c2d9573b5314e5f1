"""`neurojax harvest`: closed-loop trials on development seeds, recording what the classifier receives, labelled."""
from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(p) -> None:
    from neurojax.cli.trials import add_trial_arguments
    add_trial_arguments(p, Path("runs/harvest"))
    p.add_argument("--max-px", type=float, default=8.0,
                   help="a step's label is the socket whose projected centre lies within this many field pixels "
                        "of the selective peak's centroid")


def main(args) -> int:
    from neurojax.experiments.classifier import harvest
    from neurojax.experiments.seeds import check_development_seeds
    from neurojax.experiments.trials import build_env, make_items, provenance
    from neurojax.cli.trials import config_from_args
    from neurojax.sweeps import store as sweep

    if not args.max_px > 0:
        raise ValueError(f"--max-px {args.max_px}: allowed > 0 (field pixels)")
    check_development_seeds(range(args.seed, args.seed + max(args.n, 1)), "harvest")
    cfg = config_from_args(args)
    prov = provenance(cfg, args.set)
    sweep.check_resumable(args.out, args.resume, prov, args.allow_provenance_change)
    env, info = build_env(cfg)
    items = make_items(args.n, args.target, args.seed, env.pipe.classes)
    meta = {"config": str(args.config), "robot_config": str(args.robot_config), "time_limit_s": args.time_limit,
            "max_px": args.max_px, "numerics": env.pipe.net.spec.numerics, **info}
    sweep.run_sweep(harvest.chunk_runner(env, args.out, max_px=args.max_px), items, args.out, chunk_size=args.chunk,
                    resume=args.resume, key_fields=("trial",), meta=meta, provenance=prov,
                    allow_provenance_change=args.allow_provenance_change)
    views = harvest.load([args.out])
    path = harvest.write_summary(args.out, views, {"meta": meta, "provenance": prov})
    s = harvest.summary(views)
    print(f"{s['views']} labelled views from {s['trials']} trials: "
          + ", ".join(f"{k} {v}" for k, v in s["views_per_socket"].items()))
    print(f"wrote {args.out / 'records.csv'}, {args.out / 'parts'}/, {path}", file=sys.stderr)
    return 0
