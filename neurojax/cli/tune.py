"""`neurojax tune`: an evolution strategy over config keys on home-pose runs; best config and a held-out check."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--space", action="append", default=[], metavar="KEY=LO:HI",
                   help="tune KEY within [LO, HI] (both integers: integer values); repeat")
    p.add_argument("--generations", type=int, default=4, help="generations of the evolution strategy")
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
    p.add_argument("--steps", type=int, default=300, help="steps per home-pose trial")
    p.add_argument("--chunk", type=int, default=1, help="points per compiled call")
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML to start from (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="fixed pipeline overrides for every point")
    p.add_argument("--rig", choices=["full", "cpu"], default="full",
                   help="camera/DVS rig: full = configs/scene.toml (as neurojax run), cpu = configs/rig_cpu.toml")
    p.add_argument("--out", type=Path, default=Path("runs/tune"), help="output folder")
    p.add_argument("--write-config", type=Path, default=None, metavar="TOML",
                   help="also write the tuned config here (e.g. configs/tuned.toml)")
    p.add_argument("--resume", action="store_true",
                   help="replay the evaluations in OUT/progress.jsonl (same arguments) and continue")
    p.add_argument("--allow-provenance-change", action="store_true",
                   help="with --resume: continue although the commit, a config or the classifier weights changed")


def _seeds(first: int, n: int) -> list[int]:
    return list(range(first, first + n))


def provenance(args) -> dict:
    """`provenance.collect` of a tuning run: the pipeline and scene configs, the classifier weights of
    the pipeline config with `--set`, and every `--set`."""
    from neurojax.experiments import provenance as prov
    from neurojax.paper import load_config
    weights = load_config(args.config, list(args.set)).classifier.weights
    return prov.collect({"paper.toml": args.config, "scene.toml": None}, weights, list(args.set))


def main(args) -> int:
    from neurojax.experiments import provenance as prov
    from neurojax.experiments.seeds import check_development_seeds
    from neurojax.sweeps import scan
    from neurojax.experiments import stats
    from neurojax.sweeps import tune as nt
    from neurojax.cli.scan import _targets
    from neurojax.experiments.home_pose import RIGS, load_rig

    if args.trials < 1 or args.heldout_trials < 0:
        raise ValueError("--trials must be >= 1 and --heldout-trials >= 0")
    train, held = _seeds(args.seed, args.trials), _seeds(args.heldout_seed, args.heldout_trials)
    check_development_seeds(train, f"neurojax tune --seed {args.seed} --trials {args.trials}")
    check_development_seeds(held, f"neurojax tune --heldout-seed {args.heldout_seed} --heldout-trials "
                                  f"{args.heldout_trials}")
    space = nt.parse_space(args.space)
    keys = [p.key for p in space]
    nt.check_space(space, args.config, args.set)            # validation before anything is built
    init = nt.config_values(space, args.config, args.set)
    for p in space:
        if not p.lo <= init[p.key] <= p.hi:
            raise ValueError(f"--space {p.key}={p.lo}:{p.hi} excludes the config's value {init[p.key]}")
    targets = _targets(args.targets)
    if set(train) & set(held):
        raise ValueError(f"held-out seeds {held} overlap the training seeds {train}")
    meta = {"space": args.space, "generations": args.generations, "popsize": args.popsize, "mu": args.mu,
            "sigma0": args.sigma0, "tune_seed": args.tune_seed, "train_seeds": train, "targets": targets,
            "steps": args.steps, "config": str(args.config), "set": list(args.set), "rig": args.rig}
    out = args.out
    progress = out / "progress.jsonl"
    provenance_now = provenance(args)
    memo = {}
    if args.resume:
        if not progress.is_file() or not (out / "meta.json").is_file():
            raise ValueError(f"--resume: {out} holds no tuning run to resume (no progress.jsonl and meta.json); "
                             "run without --resume")
        recorded = json.loads((out / "meta.json").read_text())
        old = {k: v for k, v in recorded.items() if k not in ("provenance", "resumed")}
        if old != meta:
            raise ValueError(f"--resume: {out}/meta.json was written with other arguments: {old}")
        prov.check_resume(recorded.get("provenance"), provenance_now, out, args.allow_provenance_change)
        for line in progress.read_text().splitlines():
            rec = json.loads(line)
            for pt, s in zip(rec["points"], rec["scores"]):
                memo[tuple(pt[k] for k in keys)] = s
        recorded["resumed"] = [*recorded.get("resumed", []), provenance_now]
    else:
        progress.unlink(missing_ok=True)
        recorded = {**meta, "provenance": provenance_now}
    out.mkdir(parents=True, exist_ok=True)
    (out / "meta.json").write_text(json.dumps(recorded, indent=2) + "\n")

    rig = load_rig(RIGS[args.rig])
    t0 = time.monotonic()
    trials = scan.make_home_trials(rig, train, targets, args.steps, cache=out / "events_train.npz")
    events_s = time.monotonic() - t0
    objective = nt.HomeObjective(keys, trials, config=args.config, sets=args.set, chunk=args.chunk)
    done = {json.loads(line)["generation"] for line in progress.read_text().splitlines()} if progress.is_file() else set()

    def log(rec):
        pts = [tuple(p[k] for k in keys) for p in rec["points"]]
        rec = {**rec, "rows": [_brief(objective.rows.get(v)) for v in pts], "wall_s": time.monotonic() - t_start}
        if rec["generation"] not in done:
            with progress.open("a") as f:
                f.write(json.dumps(rec) + "\n")
        b = rec["best_score"]
        print(f"generation {rec['generation']}: {rec['new']} new points, best {rec['best']} "
              f"final_selection_rate {b[0]:.3f}, spikes/step {-b[1]:.0f}", file=sys.stderr)

    t_start = time.monotonic()
    res = nt.tune(objective, space, args.generations, args.popsize, args.tune_seed, init=init,
                  mu=args.mu or None, sigma0=args.sigma0, memo=memo, callback=log)
    tune_s = time.monotonic() - t_start
    header = (f"# configs/paper.toml with the values found by `neurojax tune` (docs/tuning.md); every other\n"
              f"# value is the paper config's. Tuned on seeds {train[0]}..{train[-1]} x {len(targets)} targets x "
              f"{args.steps} steps,\n# {args.generations} generations x {args.popsize} points, tune seed "
              f"{args.tune_seed}; training score (final selection rate, -spikes/step) {list(res.best_score)}.\n")
    written = [nt.write_tuned_config(res.best, out / "tuned.toml", args.config, header)]
    if args.write_config:
        written.append(nt.write_tuned_config(res.best, args.write_config, args.config, header))
    summary = {"meta": meta, "best": res.best, "best_score": list(res.best_score), "start": init,
               "start_score": list(res.memo[tuple(init[k] for k in keys)]), "evaluations": len(res.memo),
               "events_s": events_s, "tune_s": tune_s, "timing": objective.timing.as_dict(),
               "provenance": provenance_now}
    if held:
        t0 = time.monotonic()
        htrials = scan.make_home_trials(rig, held, targets, args.steps, cache=out / "events_heldout.npz")
        hev_s = time.monotonic() - t0
        hobj = nt.HomeObjective(keys, htrials, config=args.config, sets=args.set, chunk=args.chunk)
        t0 = time.monotonic()
        rows = hobj.evaluate([init, res.best])
        summary["heldout"] = {"seeds": held, "events_s": hev_s, "run_s": time.monotonic() - t0}
        n = len(held) * len(targets)
        print(f"held-out: seeds {held[0]}..{held[-1]} x {len(targets)} targets = {n} trials", file=sys.stderr)
        for name, r in zip(("config", "tuned"), rows):
            hits = round(r["final_selection_rate"] * n)
            lo, hi = stats.wilson_ci(hits, n)
            pt = nt.per_target(r, targets)
            summary["heldout"][name] = {**_brief(r), "hits": hits, "per_target": pt}
            print(f"  {name:6s} final selection {hits}/{n} = {hits / n:.3f} [{lo:.3f}, {hi:.3f}]  "
                  + "  ".join(f"{g} {v:.2f}" for g, v in pt.items())
                  + f"  cos {r['cos_rate']:.2f}  classification {r['classification_accuracy']:.3f}"
                  f"  spikes/step {r['spikes_per_step']:.0f}", file=sys.stderr)
    (out / "tune.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({"best": res.best, "best_score": list(res.best_score)}))
    print("wrote " + ", ".join(str(p) for p in [progress, out / "tune.json", *written]), file=sys.stderr)
    return 0


def _brief(row: dict | None) -> dict | None:
    """The row's numbers worth keeping in the progress log."""
    if row is None:
        return None
    keep = ("final_selection_rate", "final_selection_ci95", "cos_rate", "eb2_rate", "mean_eb2_onset_step",
            "classification_accuracy", "n_classifications", "spikes_per_step", "group", "final_selections")
    return {k: row[k] for k in keep if k in row}
