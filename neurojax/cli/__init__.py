"""The `neurojax` command: thin subcommands over the library's builders and runners.

Errors end in one line on stderr: a ValueError or FileNotFoundError (bad arguments, missing input)
exits 2, any other OSError (a file-system failure during the work) 1. Ctrl-C or SIGTERM exits 130
with one line: the KeyboardInterrupt's message if a command gives one (e.g. `raise
KeyboardInterrupt("interrupted: 3 of 8 recorded in DIR; rerun with --resume")`), else "interrupted".
Compiled programs are kept on disk between runs (`cache.py`) unless `--no-cache` is given; GPU runs
repeat bit for bit (`determinism.py`).
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys

# name -> (module, help). Each module defines `add_arguments(parser)` and `main(args) -> int`, and
# imports its heavy dependencies inside `main`, so `neurojax --help` stays fast.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "train-classifier": ("neurojax.cli.train_classifier", "train the spiking socket classifier and save its fixed-point weights"),
    "train-insertion-actor": ("neurojax.cli.train_insertion_actor", "train the spiking insertion actor on recorded landing points and save its fixed-point weights"),
    "eval-classifier": ("neurojax.cli.eval_classifier", "held-out accuracy of the deployed fixed-point socket classifier"),
    "reproduce": ("neurojax.cli.reproduce", "many home-pose runs per target: the reproduction table"),
    "run": ("neurojax.cli.run", "run the paper's pipeline at the home pose on the simulated DVS"),
    "verify-lava": ("neurojax.cli.verify_lava", "check neurojax against Lava trace files"),
    "loihi": ("neurojax.cli.loihi", "Loihi 2 resource, partition, energy and latency estimate"),
    "camera": ("neurojax.cli.camera", "render the socketboard and DVS event frames at the home pose"),
    "trials": ("neurojax.cli.trials", "closed-loop robot trials (search, visual servoing to contact), summary and plots"),
    "harvest": ("neurojax.cli.harvest", "closed-loop trials on development seeds recording the classifier's real input, labelled"),
    "scan": ("neurojax.cli.scan", "grid or random parameter scans over config keys, batched over points and trials"),
    "tune": ("neurojax.cli.tune", "evolution strategy over config keys on home-pose runs or robot trials; tuned TOML and held-out check"),
    "export-nir": ("neurojax.cli.export_nir", "write the classifier or the pipeline as a NIR graph with Loihi metadata"),
    "import-nir": ("neurojax.cli.import_nir", "run a NIR graph and check it step by step against the shipped classifier"),
    "export-lava": ("neurojax.cli.export_lava", "write the classifier as lava-dl netx HDF5 and the pipeline as a Lava script"),
    "report": ("neurojax.cli.report", "paper-comparison table of trial folders (three success rules, CIs, provenance); two: paired McNemar"),
}


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each flag's default, except where there is none to show (None, False, []) or the help gives it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        help_ = action.help or ""
        none = action.default is None or action.default is False or action.default == [] \
            or action.default == argparse.SUPPRESS
        if none or "default" in help_:
            return help_
        return super()._get_help_string(action)


def _parser() -> argparse.ArgumentParser:
    import neurojax
    parser = argparse.ArgumentParser(prog="neurojax", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"neurojax {neurojax.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_, formatter_class=_Formatter)
        p.set_defaults(_module=module)
        importlib.import_module(module).add_arguments(p)
        p.add_argument("--no-cache", action="store_true",
                       help="do not keep compiled programs on disk (the compilation cache: README, Speed)")
    return parser


def _one_line(err: BaseException) -> str:
    """An OSError as "reason: path" (no errno), anything else as its message's first line."""
    if isinstance(err, OSError) and err.strerror:
        where = f": {err.filename}" if err.filename else ""
        return f"{err.strerror}{where}"
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _interrupt(signum, frame) -> None:
    """The SIGTERM handler: stop the command as Ctrl-C does."""
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_interrupts():
    """SIGTERM raises KeyboardInterrupt while the command runs (as Ctrl-C does), then the old handler is back."""
    try:
        old = signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    name = f"neurojax {args.command}"
    from neurojax.cli import determinism
    determinism.enable()
    if not args.no_cache:
        from neurojax.cli import cache
        cache.enable()
    try:
        with _sigterm_interrupts():
            return int(importlib.import_module(args._module).main(args) or 0)
    except FileNotFoundError as err:
        print(f"{name}: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except ValueError as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"{name}: error: {_one_line(err)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        print(f"{name}: {_one_line(err) if str(err) else 'interrupted'}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
