"""`neurojax loihi`: Loihi resource, partition, energy and latency estimate of the pipeline network.

Costs the paper's pipeline (`neurojax.paper.build_pipeline`), or with `--demo` a small built-in network.
`--from-run DIR` reads DIR/traces.npz: keys "spikes/<population or input>", bool [T, *shape].
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def add_arguments(p) -> None:
    p.add_argument("--config", help="pipeline config TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override pipeline config values, e.g. --set relational.gate_radius=7")
    p.add_argument("--demo", action="store_true", help="report the built-in paper-like demo network instead")
    p.add_argument("--insertion-actor", nargs="?", const="", default=None, metavar="WEIGHTS",
                   help="report the spiking insertion actor instead (the shipped weights, or WEIGHTS .npz); it runs "
                        "model.steps + 3 network steps per 20 ms control step")
    p.add_argument("--hardware", default="loihi2", help="preset name (loihi2, loihi1) or TOML path")
    p.add_argument("--hw-set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help='override hardware values, e.g. --hw-set mapping.blocksum="dense"')
    p.add_argument("--from-run", metavar="DIR", help="folder with traces.npz of recorded spikes")
    p.add_argument("--out", metavar="DIR", help="write DIR/summary.json and DIR/report.json")
    p.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier report in --out")
    p.add_argument("--kernel", type=int, default=25, help="demo DNF kernel size (25 or 3)")


OUTPUTS = ("summary.json", "report.json")


def load_spikes(run_dir: str | Path) -> dict[str, np.ndarray]:
    """Recorded spikes of DIR/traces.npz: {"spikes/<name>": bool [T, *shape]} -> {name: array}."""
    path = Path(run_dir) / "traces.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    with np.load(path) as f:
        return {k.split("/", 1)[1]: f[k] for k in f.files if k.startswith("spikes/")}


def _network(args):
    """The paper's pipeline (configs/paper.toml or --config), or the built-in demo with --demo."""
    if args.insertion_actor is not None:
        from neurojax.engine.network import build
        from neurojax.paper import insertion_actor
        w = insertion_actor.load_weights(args.insertion_actor or None)
        return build(insertion_actor.network_spec(w)), f"the spiking insertion actor ({args.insertion_actor or 'shipped'})"
    if args.demo:
        from neurojax.loihi.demo import demo_network
        return demo_network(kernel=args.kernel), f"built-in demo network (kernel {args.kernel})"
    from neurojax.paper import build_pipeline, load_config
    cfg = load_config(args.config, args.set)
    return build_pipeline(cfg).net, f"the paper's pipeline ({args.config or 'configs/paper.toml'})"


def main(args) -> int:
    from neurojax.cli.paths import check_dir
    from neurojax.loihi import format_report, load_hardware, report, sources

    if (args.demo or args.insertion_actor is not None) and args.set:
        raise ValueError("--set changes the pipeline config; --demo and --insertion-actor have none "
                         "(use --hw-set for hardware)")
    if args.out:
        check_dir(args.out, OUTPUTS, args.overwrite)
    hw = load_hardware(args.hardware, tuple(args.hw_set))
    net, what = _network(args)
    spikes = load_spikes(args.from_run) if args.from_run else None
    r = report(net, spikes, hw)
    print(f"network: {what}")
    print(format_report(r, sources(args.hardware)))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        keys = ("neurons", "synapses", "cores", "chips", "power_w_total", "power_w_dynamic",
                "latency_ms_per_step", "energy_mj_per_step_dynamic")
        (out / "summary.json").write_text(json.dumps({k: r[k] for k in keys}, indent=2))
        (out / "report.json").write_text(json.dumps(r, indent=2, default=float))
        print(f"wrote {out / 'summary.json'}")
    return 0
