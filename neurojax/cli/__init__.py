"""The `neurojax` command: thin subcommands over the library's builders and runners."""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, help). Each module defines `add_arguments(parser)` and `main(args) -> int`;
# modules are imported lazily so `neurojax --help` stays fast and one broken extra never blocks another.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "train-classifier": ("neurojax.cli.train_classifier", "train the spiking socket classifier and save its fixed-point weights"),
    "eval-classifier": ("neurojax.cli.eval_classifier", "held-out accuracy of the deployed fixed-point socket classifier"),
    "reproduce": ("neurojax.cli.reproduce", "many home-pose runs per target: the reproduction table"),
    "run": ("neurojax.cli.run", "run the paper's pipeline at the home pose on the simulated DVS"),
    "verify-lava": ("neurojax.cli.verify_lava", "check neurojax against Lava trace files"),
    "loihi": ("neurojax.cli.loihi", "Loihi 2 resource, partition, energy and latency estimate"),
    "camera": ("neurojax.cli.camera", "render the socketboard and DVS event frames at the home pose"),
    "trials": ("neurojax.cli.trials", "closed-loop robot trials (search, visual servoing to contact), summary and plots"),
    "scan": ("neurojax.cli.scan", "grid or random parameter scans over config keys, batched over points and trials"),
    "tune": ("neurojax.cli.tune", "evolution strategy over config keys on home-pose runs; tuned TOML and held-out check"),
}


def _parser() -> argparse.ArgumentParser:
    import neurojax
    parser = argparse.ArgumentParser(prog="neurojax", description=__doc__)
    parser.add_argument("--version", action="version", version=f"neurojax {neurojax.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_)
        p.set_defaults(_module=module)
        importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return int(importlib.import_module(args._module).main(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"neurojax {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
