"""`neurojax tune`: an evolution strategy over config keys on home-pose runs or closed-loop robot trials;
best config and a held-out check."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

HOME_STEPS = 300               # --steps default: steps per home-pose trial
ROBOT_TIME_LIMIT_S = 60.0      # --time-limit default: seconds per robot trial (as `neurojax trials`)
MODE_OPTIONS = {"home": {"steps": "--steps"}, "robot": {"time_limit": "--time-limit", "backend": "--backend"}}


def add_arguments(p) -> None:
    p.add_argument("--mode", choices=["home", "robot"], default="home",
                   help="home: home-pose runs, score (final selection rate, -spikes/step); robot: closed-loop "
                        "robot trials, score (servo success + 4 mm success, -offset): docs/tuning.md")
    p.add_argument("--space", action="append", default=[], metavar="KEY=LO:HI",
                   help="tune KEY within [LO, HI] (both integers: integer values); repeat")
    p.add_argument("--generations", type=int, default=4,
                   help="generations of the evolution strategy (a resume may give more, to go on, or fewer)")
    p.add_argument("--popsize", type=int, default=6, help="points per generation (lambda)")
    p.add_argument("--mu", type=int, default=0, help="parents per generation (default popsize // 2)")
    p.add_argument("--sigma0", type=float, default=0.3, help="initial step, fraction of each key's range")
    p.add_argument("--tune-seed", type=int, default=0, help="seed of the evolution strategy")
    p.add_argument("--trials", type=int, default=6, help="training trial seeds (seed .. seed + trials - 1)")
    p.add_argument("--seed", type=int, default=0,
                   help="first training trial seed; development seeds only (0 <= seed < 1,000,000: docs/trials.md)")
    p.add_argument("--heldout-trials", type=int, default=8, help="held-out seeds for best vs config (0: skip)")
    p.add_argument("--heldout-seed", type=int, default=1000,
                   help="first held-out seed (never used in tuning; a development seed too)")
    p.add_argument("--targets", default="all", help="comma-separated targets per seed, or all")
    p.add_argument("--steps", type=int, default=None, help=f"home mode: steps per home-pose trial (default {HOME_STEPS})")
    p.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                   help=f"robot mode: seconds per trial (default {ROBOT_TIME_LIMIT_S:g})")
    p.add_argument("--backend", choices=["auto", "mjx", "native"], default=None,
                   help="robot mode: physics (default auto: mjx where a GPU is present, else native)")
    p.add_argument("--chunk", type=int, default=None,
                   help="points per compiled call (default: home mode 1, robot mode all points of a generation)")
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML to start from (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="fixed overrides for every point (robot mode: robot./camera./dvs./... as in trials)")
    p.add_argument("--rig", choices=["auto", "full", "cpu"], default="auto",
                   help="camera/DVS rig: full = configs/scene.toml (as neurojax run), cpu = configs/rig_cpu.toml; "
                        "auto: full in home mode, as `neurojax trials` in robot mode (cpu on native, full on mjx)")
    p.add_argument("--out", type=Path, default=Path("runs/tune"), help="output folder")
    p.add_argument("--write-config", type=Path, default=None, metavar="TOML",
                   help="also write the tuned config here (e.g. configs/tuned.toml)")
    p.add_argument("--resume", action="store_true",
                   help="replay the evaluations in OUT/progress.jsonl (same arguments) and continue")
    p.add_argument("--allow-provenance-change", action="store_true",
                   help="with --resume: continue although the commit, a config or the classifier weights changed")


def check_mode_options(args) -> None:
    """Refuse an option of the other mode and a bad robot-mode value, naming the option (before anything is built)."""
    for mode, options in MODE_OPTIONS.items():
        for dest, flag in options.items():
            if mode != args.mode and getattr(args, dest) is not None:
                raise ValueError(f"{flag} is a {mode}-mode option (--mode {mode}), not for --mode {args.mode}")
    if args.chunk is not None and args.chunk < 1:
        raise ValueError(f"--chunk must be >= 1, got {args.chunk}")
    if args.time_limit is not None and not args.time_limit > 0:
        raise ValueError(f"--time-limit must be > 0 seconds, got {args.time_limit}")


def _seeds(first: int, n: int) -> list[int]:
    return list(range(first, first + n))


def provenance(args) -> dict:
    """`provenance.collect` of a tuning run, as of a scan in the same mode (`neurojax.cli.scan.provenance`):
    the pipeline and scene configs (robot mode: the robot's too), the classifier weights and every `--set`."""
    from neurojax.cli import scan as cli_scan
    return cli_scan.provenance(args)


def check_sets(mode: str, sets) -> list[str]:
    """The pipeline `--set`s; in home mode camera/DVS/robot keys are refused (one event stream, no robot)."""
    from neurojax.experiments.trials import Overrides
    routed = Overrides.route(sets)
    world = routed.robot + routed.rig
    if mode == "home" and world:
        raise ValueError(f"--set {world[0]}: camera/DVS/robot keys need --mode robot")
    return list(routed.pipeline)


def main(args) -> int:
    from neurojax.experiments import provenance as prov
    from neurojax.experiments.seeds import check_development_seeds
    from neurojax.sweeps import scan
    from neurojax.sweeps import tune as nt
    from neurojax.cli.scan import _targets

    check_mode_options(args)
    if args.trials < 1 or args.heldout_trials < 0:
        raise ValueError("--trials must be >= 1 and --heldout-trials >= 0")
    train, held = _seeds(args.seed, args.trials), _seeds(args.heldout_seed, args.heldout_trials)
    check_development_seeds(train, f"neurojax tune --seed {args.seed} --trials {args.trials}")
    check_development_seeds(held, f"neurojax tune --heldout-seed {args.heldout_seed} --heldout-trials "
                                  f"{args.heldout_trials}")
    pipe_set = check_sets(args.mode, args.set)
    space = nt.parse_space(args.space)
    keys = [p.key for p in space]
    nt.check_space(space, args.config, pipe_set)            # validation before anything is built
    init = nt.config_values(space, args.config, pipe_set)
    for p in space:
        if not p.lo <= init[p.key] <= p.hi:
            raise ValueError(f"--space {p.key}={p.lo}:{p.hi} excludes the config's value {init[p.key]}")
    targets = _targets(args.targets)
    if set(train) & set(held):
        raise ValueError(f"held-out seeds {held} overlap the training seeds {train}")
    meta = {"mode": args.mode, "space": args.space, "generations": args.generations, "popsize": args.popsize,
            "mu": args.mu, "sigma0": args.sigma0, "tune_seed": args.tune_seed, "train_seeds": train,
            "targets": targets, "config": str(args.config), "set": list(args.set)}
    if args.mode == "home":
        steps, chunk = HOME_STEPS if args.steps is None else args.steps, args.chunk or 1
        meta.update(steps=steps, rig="full" if args.rig == "auto" else args.rig)
    else:
        time_limit = ROBOT_TIME_LIMIT_S if args.time_limit is None else args.time_limit
        chunk = args.chunk or args.popsize
        base = scan.robot_trials_config(args.backend or "auto", args.rig, time_limit, args.config, args.set)
        meta.update(time_limit_s=time_limit, backend=base.backend, rig=base.rig)
    out = args.out
    progress = out / "progress.jsonl"
    provenance_now = provenance(args)
    memo = {}
    if args.resume:
        if not progress.is_file() or not (out / "meta.json").is_file():
            raise ValueError(f"--resume: {out} holds no tuning run to resume (no progress.jsonl and meta.json); "
                             "run without --resume")
        recorded = json.loads((out / "meta.json").read_text())
        # the strategy's draws do not depend on the number of generations, so a resume may change it
        fixed = ("provenance", "resumed", "generations")
        old = {"mode": "home", **{k: v for k, v in recorded.items() if k not in fixed}}
        if old != {k: v for k, v in meta.items() if k != "generations"}:
            raise ValueError(f"--resume: {out}/meta.json was written with other arguments: {old}")
        prov.check_resume(recorded.get("provenance"), provenance_now, out, args.allow_provenance_change)
        for line in progress.read_text().splitlines():
            rec = json.loads(line)
            for pt, s in zip(rec["points"], rec["scores"]):
                memo[tuple(pt[k] for k in keys)] = s
        recorded.update(generations=args.generations, resumed=[*recorded.get("resumed", []), provenance_now])
    else:
        progress.unlink(missing_ok=True)
        recorded = {**meta, "provenance": provenance_now}
    out.mkdir(parents=True, exist_ok=True)
    (out / "meta.json").write_text(json.dumps(recorded, indent=2) + "\n")

    if args.mode == "home":
        from neurojax.experiments.home_pose import RIGS, load_rig
        rig = load_rig(RIGS[meta["rig"]])

        def make_objective(seeds, cache, n_points):
            trials = scan.make_home_trials(rig, seeds, targets, steps, cache=out / cache)
            return nt.HomeObjective(keys, trials, config=args.config, sets=pipe_set, chunk=chunk)
    else:
        build_env = scan.robot_env_builder(base)

        def make_objective(seeds, cache, n_points):
            return nt.RobotObjective(keys, build_env, seeds, targets, chunk=min(chunk, n_points))

    t0 = time.monotonic()
    objective = make_objective(train, "events_train.npz", args.popsize)
    events_s = time.monotonic() - t0
    done = {json.loads(line)["generation"] for line in progress.read_text().splitlines()} if progress.is_file() else set()

    def log(rec):
        pts = [tuple(p[k] for k in keys) for p in rec["points"]]
        rec = {**rec, "rows": [_brief(objective.rows.get(v), args.mode) for v in pts],
               "wall_s": time.monotonic() - t_start}
        if rec["generation"] not in done:
            with progress.open("a") as f:
                f.write(json.dumps(rec) + "\n")
        print(f"generation {rec['generation']}: {rec['new']} new points, best {rec['best']} "
              f"{_score_text(args.mode, rec['best_score'])}", file=sys.stderr)

    t_start = time.monotonic()
    res = nt.tune(objective, space, args.generations, args.popsize, args.tune_seed, init=init,
                  mu=args.mu or None, sigma0=args.sigma0, memo=memo, callback=log)
    tune_s = time.monotonic() - t_start
    header = _header(args, meta, train, targets, res.best_score)
    written = [nt.write_tuned_config(res.best, out / "tuned.toml", args.config, header)]
    if args.write_config:
        written.append(nt.write_tuned_config(res.best, args.write_config, args.config, header))
    summary = {"meta": meta, "best": res.best, "best_score": list(res.best_score), "start": init,
               "start_score": list(res.memo[tuple(init[k] for k in keys)]), "evaluations": len(res.memo),
               **({"events_s": events_s} if args.mode == "home" else {}), "tune_s": tune_s,
               "timing": objective.timing.as_dict(), "provenance": provenance_now}
    if held:
        pair = [init] if res.best == init else [init, res.best]   # the start is still the best: run it once
        t0 = time.monotonic()
        hobj = make_objective(held, "events_heldout.npz", len(pair))
        hev_s = time.monotonic() - t0
        t0 = time.monotonic()
        rows = hobj.evaluate(pair)
        summary["heldout"] = {"seeds": held, **({"events_s": hev_s} if args.mode == "home" else {}),
                              "run_s": time.monotonic() - t0}
        n = len(held) * len(targets)
        print(f"held-out: seeds {held[0]}..{held[-1]} x {len(targets)} targets = {n} trials", file=sys.stderr)
        for name, r in zip(("config", "tuned"), (rows[0], rows[-1])):
            entry, line = (_heldout_home if args.mode == "home" else _heldout_robot)(r, n, targets)
            summary["heldout"][name] = entry
            print(f"  {name:6s} {line}", file=sys.stderr)
    (out / "tune.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({"best": res.best, "best_score": list(res.best_score)}))
    print("wrote " + ", ".join(str(p) for p in [progress, out / "tune.json", *written]), file=sys.stderr)
    return 0


def _score_text(mode: str, score) -> str:
    """A generation's best score in words."""
    if mode == "home":
        return f"final_selection_rate {score[0]:.3f}, spikes/step {-score[1]:.0f}"
    return f"servo + 4 mm success {score[0]:.3f}, offset of successes {-score[1]:.2f} mm"


def _header(args, meta: dict, train: list[int], targets: list[str], best_score) -> str:
    """tuned.toml's header: how the file was made (mode, trials, steps or time limit and backend, the ES)."""
    seeds = f"seeds {train[0]}..{train[-1]} x {len(targets)} targets"
    es = f"{args.generations} generations x {args.popsize} points, tune seed {args.tune_seed}"
    if args.mode == "home":
        return (f"# configs/paper.toml with the values found by `neurojax tune` (docs/tuning.md); every other\n"
                f"# value is the paper config's. Tuned on {seeds} x {meta['steps']} steps,\n# {es}; "
                f"training score (final selection rate, -spikes/step) {list(best_score)}.\n")
    fixed = f"# with the fixed overrides --set {' '.join(args.set)}\n" if args.set else ""
    return (f"# configs/paper.toml with the values found by `neurojax tune --mode robot` (docs/tuning.md); every\n"
            f"# other value is the paper config's. Tuned in robot mode on closed-loop trials: {seeds},\n"
            f"# time limit {meta['time_limit_s']:g} s per trial, backend {meta['backend']}, rig {meta['rig']}; {es};\n"
            f"{fixed}# training score (servo_success_rate + servo_success_rate_4mm, -offset_success_mm) "
            f"{list(best_score)}.\n")


def _heldout_home(row: dict, n: int, targets: list[str]) -> tuple[dict, str]:
    """A home-mode held-out row: its tune.json entry and its printed line."""
    from neurojax.experiments import stats
    from neurojax.sweeps import tune as nt
    hits = round(row["final_selection_rate"] * n)
    lo, hi = stats.wilson_ci(hits, n)
    pt = nt.per_target(row, targets)
    line = (f"final selection {hits}/{n} = {hits / n:.3f} [{lo:.3f}, {hi:.3f}]  "
            + "  ".join(f"{g} {v:.2f}" for g, v in pt.items())
            + f"  cos {row['cos_rate']:.2f}  classification {row['classification_accuracy']:.3f}"
            f"  spikes/step {row['spikes_per_step']:.0f}")
    return {**_brief(row, "home"), "hits": hits, "per_target": pt}, line


def _heldout_robot(row: dict, n: int, targets: list[str]) -> tuple[dict, str]:
    """A robot-mode held-out row: its tune.json entry (the row, hits under both servo rules, the score)
    and its printed line."""
    from neurojax.sweeps import tune as nt
    hits, hits_4mm = round(row["servo_success_rate"] * n), round(row["servo_success_rate_4mm"] * n)
    lo, hi = row["servo_success_rate_ci95"]
    line = (f"servo success {hits}/{n} = {hits / n:.3f} [{lo:.3f}, {hi:.3f}]  4 mm {hits_4mm}/{n}  "
            f"offset of successes {row['offset_success_mm']:.2f} mm  "
            f"classification {row['classification_accuracy']:.3f}")
    return {**_brief(row, "robot"), "hits": hits, "hits_4mm": hits_4mm, "score": list(nt.robot_score(row))}, line


HOME_ROW_KEYS = ("final_selection_rate", "final_selection_ci95", "cos_rate", "eb2_rate", "mean_eb2_onset_step",
                 "classification_accuracy", "n_classifications", "spikes_per_step", "group", "final_selections")


def _brief(row: dict | None, mode: str) -> dict | None:
    """The row's numbers worth keeping in the progress log (robot mode: `scan.ROBOT_METRICS` with their
    95 % intervals, the contact rate, the rates per target and the sockets each trial visited)."""
    if row is None:
        return None
    if mode == "home":
        keep = HOME_ROW_KEYS
    else:
        from neurojax.sweeps.scan import ROBOT_METRICS
        keep = ("trials", *ROBOT_METRICS, *(f"{k}_ci95" for k in ROBOT_METRICS), "contact_rate", "by_target",
                "visited")
    return {k: row[k] for k in keep if k in row}
