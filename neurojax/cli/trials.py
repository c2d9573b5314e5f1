"""`neurojax trials`: closed-loop robot trials (search, then visual servoing to contact), swept and summarised."""
from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path


def add_arguments(p) -> None:
    add_trial_arguments(p, Path("runs/trials"))
    p.add_argument("--render", type=int, default=None, metavar="K", help="save trial K as a PNG strip")
    p.add_argument("--no-energy", action="store_true", help="skip the Loihi 2 energy estimate (energy_mj = NaN)")
    p.add_argument("--insertion", action="store_true",
                   help="after the first contact, search for the hole (insertion.policy: classical or spiking; both "
                        "backends; turns on insertion.enabled, the socket holes; records add inserted, "
                        "insertion_time_s, peak_force_n)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="native backend: run chunks in N processes at once (records as with 1; give each a chunk)")
    p.add_argument("--insertion-time", type=float, default=30.0, metavar="SECONDS",
                   help="with --insertion: search time after the first contact (simulated s)")


def add_trial_arguments(p, out: Path) -> None:
    """The flags that choose and build closed-loop trials (shared with `neurojax harvest`)."""
    p.add_argument("--n", type=int, default=8, help="number of trials")
    p.add_argument("--target", default="random", help="usb, ethernet, hdmi, displayport or random (per trial)")
    p.add_argument("--seed", type=int, default=0, help="trial k uses seed + k")
    p.add_argument("--backend", choices=["auto", "mjx", "native"], default="auto",
                   help="auto: mjx if a GPU is present, else native (C MuJoCo)")
    p.add_argument("--numerics", choices=["fixed", "float"], default=None,
                   help="Loihi fixed point or Lava's floating-point model (default: the config's run.numerics)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="SECONDS", help="per trial (simulated s)")
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--robot-config", type=Path, default=None, help="robot TOML (default configs/robot.toml)")
    p.add_argument("--rig", choices=["auto", "cpu", "full"], default="auto",
                   help="camera/DVS rig: full = configs/scene.toml (640x480, 10 sub-samples), cpu = 160x120, "
                        "5 sub-samples (docs/trials.md); auto: cpu on the native backend, full on mjx")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="overrides, each to the config that has its section: scene/camera/tremor/dvs -> the rig, "
                        "backend/arm/tool/home/physics/controller -> configs/robot.toml, else the pipeline")
    p.add_argument("--out", type=Path, default=out, help="output folder")
    p.add_argument("--resume", action="store_true", help="continue the sweep recorded in --out")
    p.add_argument("--allow-provenance-change", action="store_true",
                   help="with --resume: continue although the commit, a config or the classifier weights changed")
    p.add_argument("--chunk", type=int, default=8, help="trials per batch")


def config_from_args(args):
    """The typed trials config of the command line's flags."""
    from neurojax.experiments.trials import Overrides, TrialsConfig
    return TrialsConfig(backend=args.backend, rig=args.rig, numerics=args.numerics, time_limit_s=args.time_limit,
                        pipeline_config=args.config, robot_config=args.robot_config,
                        overrides=Overrides.route(args.set),
                        insertion_s=args.insertion_time if getattr(args, "insertion", False) else None)


def main(args) -> int:
    from neurojax.experiments import closed_loop as trial
    from neurojax.experiments.seeds import seed_set
    from neurojax.experiments.trials import (build_env, chunk_runner, format_table, make_items, pick_backend, plots,
                                             provenance, render_strip, summarize)
    from neurojax.cli import cache
    from neurojax.sweeps import store as sweep

    cfg = config_from_args(args)
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.jobs > 1 and pick_backend(cfg.backend) != "native":
        raise ValueError("--jobs runs native-backend chunks in parallel processes; the mjx backend batches on one "
                         "device: use --jobs 1 and a larger --chunk")
    prov = provenance(cfg, args.set)
    sweep.check_resumable(args.out, args.resume, prov, args.allow_provenance_change)   # before building anything
    env, info = build_env(cfg)
    items = make_items(args.n, args.target, args.seed, env.pipe.classes)
    energy = None if args.no_energy else trial.make_energy_model(env.pipe.net)
    meta = {"config": str(args.config), "robot_config": str(args.robot_config), "time_limit_s": args.time_limit,
            "numerics": env.pipe.net.spec.numerics, "energy": energy is not None, **info}
    if cfg.insertion_s is not None:
        meta["insertion_time_s"] = cfg.insertion_s
    if args.jobs > 1:
        runner = worker_pool(cfg, args.jobs, energy is not None, None if args.no_cache else str(cache.folder()))
    else:
        runner = contextlib.nullcontext((None, chunk_runner(env, energy, insertion_s=cfg.insertion_s)))
    with runner as (pool, run_chunk):
        records = sweep.run_sweep(run_chunk, items, args.out, chunk_size=args.chunk, resume=args.resume,
                                  key_fields=("trial",), meta=meta, provenance=prov,
                                  allow_provenance_change=args.allow_provenance_change, executor=pool)
    summary = summarize(records)
    summary["seed_set"] = seed_set(it["seed"] for it in items)
    summary["success_radius_mm"] = env.arm.spec.ctrl.success_radius * 1e3
    summary["energy_note"] = ("Loihi 2 model estimate (neurojax.loihi.energy_per_trial) over the trial's "
                              "recorded spikes; trials over 400 steps are costed on every k-th step, scaled"
                              if energy is not None else "not computed (--no-energy)")
    summary["meta"] = meta
    summary["provenance"] = prov
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(format_table(summary))
    written = plots(records, env, args.out)
    if args.render is not None:
        written.append(render_strip(cfg, items, args.render, args.out / f"trial_{args.render}.png"))
    print("wrote " + ", ".join(str(p) for p in [args.out / "records.csv", args.out / "summary.json", *written]),
          file=sys.stderr)
    return 0


_WORKER: dict = {}  # the run_chunk of this worker process (`worker_pool`)


def _start_worker(cfg, energy: bool, cache_dir: str | None) -> None:
    """Pool initializer: build this process's Env and chunk runner once, as the parent builds its own."""
    from neurojax.cli import cache, determinism
    determinism.enable()
    if cache_dir is not None:
        cache.enable(Path(cache_dir))
    from neurojax.experiments import closed_loop as trial
    from neurojax.experiments.trials import build_env, chunk_runner
    env, _ = build_env(cfg)
    _WORKER["run"] = chunk_runner(env, trial.make_energy_model(env.pipe.net) if energy else None,
                                  insertion_s=cfg.insertion_s)


def _worker_chunk(items: list[dict]) -> list[dict]:
    return _WORKER["run"](items)


@contextlib.contextmanager
def worker_pool(cfg, jobs: int, energy: bool, cache_dir: str | None):
    """`jobs` processes that each run whole chunks of native trials: yields (executor, run_chunk) for `run_sweep`.

    Each process builds and compiles its own Env (the compilation cache shares the programs); a chunk
    runs in one process exactly as it runs alone, so the records equal a serial run's. Processes are
    spawned, not forked, as JAX's threads do not survive a fork. On an interrupt or error the workers
    are terminated rather than waited for.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_start_worker,
                               initargs=(cfg, energy, cache_dir))
    try:
        yield pool, _worker_chunk
    except BaseException:
        for proc in multiprocessing.active_children():
            proc.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
