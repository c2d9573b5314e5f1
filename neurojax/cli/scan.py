"""`neurojax scan`: grid or random parameter scans over config keys, batched over points and trials."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--mode", choices=["home", "robot"], default="home",
                   help="home: pipeline runs at the home pose; robot: closed-loop robot trials")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="scan KEY over these values (repeat for a grid; values as TOML, lists in brackets)")
    p.add_argument("--random", action="append", default=[], metavar="KEY=LO:HI",
                   help="draw KEY uniformly in [LO, HI] (integers stay integers); with --points")
    p.add_argument("--points", type=int, default=0, help="number of random points")
    p.add_argument("--scan-seed", type=int, default=0, help="seed of the random points")
    p.add_argument("--trials", type=int, default=2, help="trial seeds per point (seed .. seed + trials - 1)")
    p.add_argument("--seed", type=int, default=0,
                   help="first trial seed; development seeds only (0 <= seed < 1,000,000: docs/trials.md)")
    p.add_argument("--targets", default="all", help="comma-separated targets per seed, or all (the four sockets)")
    p.add_argument("--steps", type=int, default=300, help="home mode: steps per trial")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="SECONDS", help="robot mode: per trial")
    p.add_argument("--chunk", type=int, default=4, help="points per compiled call (memory)")
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="fixed overrides for every point (robot mode: robot./camera./dvs./... as in trials)")
    p.add_argument("--rig", choices=["auto", "cpu", "full"], default="auto",
                   help="camera/DVS rig: full = configs/scene.toml, cpu = configs/rig_cpu.toml; auto: full "
                        "for home, as `neurojax trials` for robot")
    p.add_argument("--numerics", choices=["fixed", "float"], default=None,
                   help="Loihi fixed point or Lava's floating-point model (default: the config's run.numerics)")
    p.add_argument("--backend", choices=["auto", "mjx", "native"], default="auto", help="robot mode")
    p.add_argument("--energy-steps", type=int, default=30,
                   help="home mode: Loihi energy costed on ~N sampled steps per trial (0: off)")
    p.add_argument("--energy", action="store_true", help="robot mode: Loihi energy per trial (slow)")
    p.add_argument("--out", type=Path, default=Path("runs/scan"), help="output folder")
    p.add_argument("--resume", action="store_true", help="continue the scan recorded in --out")
    p.add_argument("--allow-provenance-change", action="store_true",
                   help="with --resume: continue although the commit, a config or the classifier weights changed")


def _targets(text: str) -> list[str]:
    from neurojax.paper.config import CLASSES
    if text == "all":
        return list(CLASSES)
    out = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in out if t not in CLASSES]
    if bad or not out:
        raise ValueError(f"--targets {text!r}; allowed: all or a comma list of {', '.join(CLASSES)}")
    return out


def provenance(args) -> dict:
    """`provenance.collect` of a scan: the pipeline and scene configs (robot mode: the robot's too),
    the classifier weights of the pipeline config with the fixed `--set`s, and those `--set`s."""
    from neurojax.experiments import provenance as prov
    from neurojax.experiments.trials import Overrides
    from neurojax.paper import load_config
    weights = load_config(args.config, list(Overrides.route(args.set).pipeline)).classifier.weights
    configs = {"paper.toml": args.config, "scene.toml": None, **({"robot.toml": None} if args.mode == "robot" else {})}
    return prov.collect(configs, weights, list(args.set))


def main(args) -> int:
    from neurojax.experiments.seeds import check_development_seeds
    from neurojax.experiments.trials import Overrides
    from neurojax.sweeps import scan, store as sweep

    if args.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {args.trials}")
    seeds = list(range(args.seed, args.seed + args.trials))
    check_development_seeds(seeds, f"neurojax scan --seed {args.seed} --trials {args.trials}")
    keys, points = scan.make_points(args.grid, args.random, args.points, args.scan_seed)
    targets = _targets(args.targets)
    prov = provenance(args)
    sweep.check_resumable(args.out, args.resume, prov, args.allow_provenance_change)   # before any events or jit
    meta = {"mode": args.mode, "keys": keys, "config": str(args.config), "set": list(args.set),
            "seeds": seeds, "targets": targets, "rig": args.rig, "numerics": args.numerics}
    args.out.mkdir(parents=True, exist_ok=True)
    timing = scan.Timing()
    if args.mode == "home":
        import time

        from neurojax.experiments.home_pose import RIGS, load_rig
        routed = Overrides.route(args.set)
        if routed.robot:
            raise ValueError(f"--set {routed.robot[0]}: robot keys need --mode robot")
        rig_set, pipe_set = list(routed.rig), list(routed.pipeline)
        if args.numerics:
            pipe_set.append(f"run.numerics={json.dumps(args.numerics)}")
        rig = load_rig(RIGS["full" if args.rig == "auto" else args.rig], rig_set)
        meta.update(steps=args.steps, energy_steps=args.energy_steps)
        t0 = time.monotonic()
        runner = scan.HomeScan(keys, points, config=args.config,
                               sets=pipe_set, chunk=args.chunk, energy_steps=args.energy_steps)
        build_s = time.monotonic() - t0
        t0 = time.monotonic()
        runner.trials = scan.make_home_trials(rig, seeds, targets, args.steps, runner.cfgs[0].input.shape,
                                              cache=args.out / "events.npz")
        runner.timing.build_s = build_s
        runner.timing.events_s = time.monotonic() - t0
        timing = runner.timing
        items, run_chunk, metrics = runner.ordered(points), runner.run_chunk, scan.HOME_METRICS
        print(f"{len(points)} points in {runner.n_groups} structure group(s), {len(seeds) * len(targets)} "
              f"trials each", file=sys.stderr)
    else:
        base = scan.robot_trials_config(args.backend, args.rig, args.time_limit, args.config, args.set, args.numerics)
        scan.check_robot_points(base, points, keys)   # every point's configs before any Env is built
        meta.update(time_limit_s=args.time_limit, backend=args.backend, energy=args.energy)
        items = points
        run_chunk = scan.robot_chunk_runner(keys, scan.robot_env_builder(base), seeds, targets, args.energy, timing)
        metrics = scan.ROBOT_METRICS
    table = sweep.run_sweep(run_chunk, items, args.out, chunk_size=args.chunk, resume=args.resume,
                            key_fields=("point",), meta=meta, unit="points", provenance=prov,
                            allow_provenance_change=args.allow_provenance_change)
    table = sorted(table, key=lambda r: r["point"])
    plots = scan.plot_scan(table, keys, metrics, args.out, random=bool(args.random),
                           config=str(args.config or "paper.toml"))
    summary = {"meta": meta, "timing": timing.as_dict(), "n_points": len(table), "provenance": prov}
    (args.out / "scan.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(scan.format_table(table, keys, metrics))
    t = timing.as_dict()
    print(f"compiled runs: {t['point_trials']} point-trials in {t['run_s']:.1f} s = {t['point_trials_per_s']:.3g} "
          f"point-trials/s ({t['compile_s']:.1f} s compiling, {t['compiles']} program(s))", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in [args.out / "records.csv", args.out / "scan.json", *plots]),
          file=sys.stderr)
    return 0
