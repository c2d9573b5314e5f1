"""`neurojax reproduce`: many home-pose runs per target -> the reproduction table (and fixed vs float)."""
from __future__ import annotations

import json
from pathlib import Path


OUTPUTS = ("fixed.json", "float.json", "divergence.json", "table.md", "summary.json")


def add_arguments(p) -> None:
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config values, e.g. --set memory.kernel.amp_exc=12 run.peak_min=12")
    p.add_argument("--seeds", type=int, default=50, help="seeds per target (seeds SEED .. SEED + N - 1)")
    p.add_argument("--seed", type=int, default=0,
                   help="first seed: below 1,000,000 development, from 1,000,000 evaluation (the paper comparison)")
    p.add_argument("--steps", type=int, default=400, help="time steps of 20 ms per run")
    p.add_argument("--batch", type=int, default=16, help="seeds per compiled call (memory)")
    p.add_argument("--targets", default="usb,ethernet,hdmi,displayport", help="comma-separated desired sockets")
    p.add_argument("--float", action="store_true", help="also run float numerics and report divergence")
    p.add_argument("--out", type=Path, default=Path("runs/reproduce"), help="output folder")
    p.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")


def main(args) -> int:
    from neurojax.cli.paths import check_dir
    from neurojax.experiments.progress import Progress
    from neurojax.paper import load_config
    from neurojax.paper.config import CLASSES
    from neurojax.experiments import reproduce as rp
    from neurojax.experiments import provenance

    if args.seeds < 1 or args.steps < 1 or args.batch < 1:
        raise ValueError("--seeds, --steps and --batch must be positive")
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    bad = [t for t in targets if t not in CLASSES]
    if bad or not targets:
        raise ValueError(f"--targets {args.targets!r}; allowed: a comma list of {', '.join(CLASSES)}")
    cfg = load_config(args.config, args.set)
    check_dir(args.out, OUTPUTS, args.overwrite)
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    seeds = list(range(args.seed, args.seed + args.seeds))
    prov = provenance.home_run(cfg, args.config, args.set)   # the code and configs as the runs start

    def runs(numerics: str) -> list[dict]:
        with Progress(len(seeds) * len(targets), "runs", f"reproduce ({numerics})") as bar:
            return rp.run(cfg, seeds, targets, args.steps, numerics, args.batch, on_batch=bar.update)

    fixed = runs("fixed")
    rp.write(fixed, args.out, "fixed")
    text = "## fixed point\n\n" + rp.table(fixed, targets)
    if args.float:
        floats = runs("float")
        rp.write(floats, args.out, "float")
        div = rp.divergence(fixed, floats)
        (args.out / "divergence.json").write_text(json.dumps(div, indent=1) + "\n")
        text += "\n\n## float\n\n" + rp.table(floats, targets) + "\n\n## fixed vs float\n\n"
        text += "\n".join(f"- {k}: differs in {v['differ']}/{v['of']} runs, median shift {v['median_abs_shift']:.0f} steps"
                          for k, v in div.items())
    from neurojax.experiments.seeds import seed_set
    text = f"seeds {seeds[0]}..{seeds[-1]} per target ({seed_set(seeds)})\n\n" + text
    (args.out / "table.md").write_text(text + "\n")
    provenance.write(args.out / "summary.json", prov)
    print(text)
    print(f"outputs in {args.out}: {', '.join(n for n in OUTPUTS if (args.out / n).is_file())}")
    return 0
