"""`neurojax run`: the paper's pipeline at the home pose on the simulated event camera."""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config values, e.g. --set selective.kernel.amp_exc=7 run.peak_min=12")
    p.add_argument("--target", default=None,
                   help="desired socket: usb, ethernet, hdmi, displayport (default: the config's run.target)")
    p.add_argument("--seed", type=int, default=None,
                   help="PRNG seed of the camera's tremor, mismatch and noise (default: the config's run.seed)")
    p.add_argument("--steps", type=int, default=None,
                   help="time steps of 20 ms to simulate (default: the config's run.steps)")
    p.add_argument("--numerics", choices=["fixed", "float"], default=None,
                   help="Loihi fixed point or Lava's floating-point model (default: the config's run.numerics)")
    p.add_argument("--events", type=Path, default=None, metavar="FILE",
                   help="recorded events instead of the simulated camera: .aedat4, .raw (EVT2/EVT3), .dat or "
                        ".csv (t,x,y,p; t in microseconds), binned into the rig's 20 ms steps (needs neurojax[events]); "
                        "--seed then seeds only the input rate code (default: the seed of the `neurojax camera` "
                        "run that wrote FILE, from the camera_summary.json beside it)")
    p.add_argument("--events-region", type=int, nargs=4, default=None, metavar=("X0", "Y0", "W", "H"),
                   help="sensor pixels pooled to 80x80 (default: the whole sensor)")
    p.add_argument("--events-start", type=int, default=None, metavar="US",
                   help="time of step 0 in the file's microseconds (default: the first event's time)")
    p.add_argument("--events-polarity", choices=["both", "on", "off"], default="both",
                   help="which events count: both summed (as the simulated DVS), on or off")
    p.add_argument("--events-sensor", type=int, nargs=2, default=None, metavar=("W", "H"),
                   help="sensor size: checked against the file's own; needed for a CSV file")
    p.add_argument("--out", type=Path, default=Path("runs/home"), help="output folder")
    p.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")


def main(args) -> int:
    from neurojax.cli.paths import check_dir
    from neurojax.experiments.progress import Progress
    from neurojax.experiments import home_pose as home
    from neurojax.experiments import provenance
    from neurojax.paper import load_config

    seed = args.seed if args.seed is not None or args.events is None else _camera_seed(args.events)
    overrides = list(args.set) + [f"run.{k}={json.dumps(v)}" for k, v in
                                  (("target", args.target), ("seed", seed), ("steps", args.steps),
                                   ("numerics", args.numerics)) if v is not None]
    cfg = load_config(args.config, overrides)
    if cfg.run.steps < 1:
        raise ValueError(f"--steps must be at least 1, got {cfg.run.steps}")
    check_dir(args.out, home.OUTPUTS, args.overwrite)
    prov = provenance.home_run(cfg, args.config, args.set)   # the code and configs as the run starts
    events = {} if args.events is None else {"recording": home.load_recording(cfg, args.events, _event_options(args))}
    with Progress(cfg.run.steps, "steps", "run") as bar:
        result = home.run_and_report(cfg, args.out, on_step=bar.set, **events)
    provenance.write(args.out / "summary.json", prov)
    print(result["text"])
    return 0


def _camera_seed(path: Path) -> int | None:
    """The seed of the `neurojax camera` run that wrote `path` (its camera_summary.json names the file), else None."""
    summary = path.parent / "camera_summary.json"
    try:
        info = json.loads(summary.read_text())
    except (OSError, ValueError):
        return None
    return int(info["seed"]) if info.get("events_file") == path.name and "seed" in info else None


def _event_options(args):
    """The --events-* flags as `EventFileOptions`; a ValueError if faery, which reads the file, is missing."""
    from neurojax.bridges import event_files

    try:
        event_files.load_faery()
    except ImportError as err:
        raise ValueError(f"--events {args.events}: {err}") from None
    return event_files.EventFileOptions(
        region=None if args.events_region is None else tuple(args.events_region), start_us=args.events_start,
        polarity=args.events_polarity, sensor=None if args.events_sensor is None else tuple(args.events_sensor))
