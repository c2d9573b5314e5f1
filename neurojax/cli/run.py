"""`neurojax run`: the paper's pipeline at the home pose on the simulated event camera."""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    p.add_argument("--target", default=None, help="desired socket: usb, ethernet, hdmi, displayport")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--numerics", choices=["fixed", "float"], default=None)
    p.add_argument("--out", type=Path, default=Path("runs/home"), help="output folder")


def main(args) -> int:
    from neurojax.experiments import home_pose as home
    from neurojax.paper import load_config

    overrides = list(args.set) + [f"run.{k}={json.dumps(v)}" for k, v in
                                  (("target", args.target), ("seed", args.seed), ("steps", args.steps),
                                   ("numerics", args.numerics)) if v is not None]
    cfg = load_config(args.config, overrides)
    result = home.run_and_report(cfg, args.out)
    print(result["text"])
    return 0
