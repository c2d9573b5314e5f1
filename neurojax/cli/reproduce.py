"""`neurojax reproduce`: many home-pose runs per target -> the reproduction table (and fixed vs float)."""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--seeds", type=int, default=50, help="seeds per target")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--batch", type=int, default=16, help="seeds per compiled call")
    p.add_argument("--targets", default="usb,ethernet,hdmi,displayport")
    p.add_argument("--float", action="store_true", help="also run float numerics and report divergence")
    p.add_argument("--out", type=Path, default=Path("runs/reproduce"))


def main(args) -> int:
    from neurojax.paper import load_config
    from neurojax.experiments import reproduce as rp

    if args.seeds < 1 or args.steps < 1:
        raise ValueError("--seeds and --steps must be positive")
    cfg = load_config(args.config, args.set)
    targets = args.targets.split(",")
    seeds = list(range(args.seeds))
    fixed = rp.run(cfg, seeds, targets, args.steps, "fixed", args.batch)
    rp.write(fixed, args.out, "fixed")
    text = "## fixed point\n\n" + rp.table(fixed, targets)
    if args.float:
        floats = rp.run(cfg, seeds, targets, args.steps, "float", args.batch)
        rp.write(floats, args.out, "float")
        div = rp.divergence(fixed, floats)
        (args.out / "divergence.json").write_text(json.dumps(div, indent=1) + "\n")
        text += "\n\n## float\n\n" + rp.table(floats, targets) + "\n\n## fixed vs float\n\n"
        text += "\n".join(f"- {k}: differs in {v['differ']}/{v['of']} runs, median shift {v['median_abs_shift']:.0f} steps"
                          for k, v in div.items())
    (args.out / "table.md").write_text(text + "\n")
    print(text)
    return 0
