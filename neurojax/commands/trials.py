"""`neurojax trials`: closed-loop robot trials (search, then visual servoing to contact), swept and summarised."""
from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

RIG_SECTIONS = ("camera.", "dvs.", "tremor.", "scene.")


def add_arguments(p) -> None:
    p.add_argument("--n", type=int, default=8, help="number of trials")
    p.add_argument("--target", default="random", help="usb, ethernet, hdmi, displayport or random (per trial)")
    p.add_argument("--seed", type=int, default=0, help="trial k uses seed + k")
    p.add_argument("--backend", choices=["auto", "mjx", "native"], default="auto",
                   help="auto: mjx if a GPU is present, else native (C MuJoCo)")
    p.add_argument("--numerics", choices=["fixed", "float"], default=None)
    p.add_argument("--time-limit", type=float, default=60.0, metavar="SECONDS", help="per trial (simulated s)")
    p.add_argument("--config", type=Path, default=None, help="pipeline TOML (default configs/paper.toml)")
    p.add_argument("--robot-config", type=Path, default=None, help="robot TOML (default configs/robot.toml)")
    p.add_argument("--rig", choices=["auto", "cpu", "full"], default="auto",
                   help="camera/DVS rig: full = configs/scene.toml (640x480, 10 sub-samples), cpu = 160x120, "
                        "5 sub-samples (docs/trials.md); auto: cpu on the native backend, full on mjx")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="overrides: camera./dvs./tremor./scene. keys go to the rig, robot.KEY to the robot "
                        "config, anything else to the pipeline config")
    p.add_argument("--out", type=Path, default=Path("runs/trials"), help="output folder")
    p.add_argument("--resume", action="store_true", help="continue the sweep recorded in --out")
    p.add_argument("--chunk", type=int, default=8, help="trials per batch")
    p.add_argument("--render", type=int, default=None, metavar="K", help="save trial K as a PNG strip")
    p.add_argument("--no-energy", action="store_true", help="skip the Loihi 2 energy estimate (energy_mj = NaN)")


def split_overrides(sets: list[str]) -> tuple[list[str], list[str], list[str]]:
    """(pipeline, robot, rig) overrides from the --set list."""
    pipe, robot, rig = [], [], []
    for s in sets:
        if s.startswith("robot."):
            robot.append(s[len("robot."):])
        elif s.startswith(RIG_SECTIONS):
            rig.append(s)
        else:
            pipe.append(s)
    return pipe, robot, rig


def pick_backend(name: str) -> str:
    import jax
    if name != "auto":
        return name
    return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"


def build(args):
    """Host side: the configs, the arm, the pipeline and the Loop of a trials run."""
    from neurojax.pipeline import build_pipeline, load_config
    from neurojax.pipeline.home import load_rig
    from robot import arm as rarm
    from robot import trial

    backend = pick_backend(args.backend)
    pipe_set, robot_set, rig_set = split_overrides(args.set)
    rig_name = args.rig if args.rig != "auto" else ("cpu" if backend == "native" else "full")
    rig = load_rig("scene.toml", (list(trial.CPU_RIG) if rig_name == "cpu" else []) + rig_set)
    rcfg = rarm.load_config(args.robot_config, [f"backend={json.dumps(backend)}"] + robot_set)
    arm = rarm.make_arm(rcfg)
    if not any(s.startswith("actor.z_centre") for s in pipe_set):
        r, c = trial.servo_point(arm, rig)
        pipe_set = [f"actor.z_centre=[{r:.2f}, {c:.2f}]"] + pipe_set
    if args.numerics:
        pipe_set.append(f"run.numerics={json.dumps(args.numerics)}")
    pcfg = load_config(args.config, pipe_set)
    pipe = build_pipeline(pcfg)
    loop = trial.make_loop(arm, pipe, rig, args.time_limit)
    return loop, {"backend": backend, "rig": rig_name, "pipeline_set": pipe_set, "robot_set": robot_set,
                  "rig_set": rig_set}


def make_items(n: int, target: str, seed: int, classes) -> list[dict]:
    import numpy as np
    if n < 1:
        raise ValueError(f"--n must be >= 1, got {n}")
    if target != "random" and target not in classes:
        raise ValueError(f"--target {target!r}; allowed: random, {', '.join(classes)}")
    rng = np.random.default_rng(seed)
    return [{"trial": k, "seed": seed + k, "target": target if target != "random" else str(rng.choice(classes))}
            for k in range(n)]


def chunk_runner(loop, energy=None, perturb=None):
    """run_chunk for `sweep.run_sweep`: a list of items -> one record per item (one batch)."""
    from robot import trial

    def run_chunk(items):
        seeds, targets = [it["seed"] for it in items], [it["target"] for it in items]
        kw = {"perturb": perturb} if perturb is not None else {}
        if loop.arm.spec.backend == "mjx":
            t0 = time.perf_counter()
            kw["progress"] = lambda t, total, ended: print(
                f"  step {t}/{total}: {ended}/{len(items)} trials ended, {time.perf_counter() - t0:.1f} s",
                flush=True)
        log = trial.run_batch(loop, seeds, targets, **kw)
        with ThreadPoolExecutor(max(1, min(len(targets), os.cpu_count() or 1))) as pool:  # numpy frees the GIL
            return list(pool.map(lambda it: trial.record(loop, log, *it, energy), enumerate(targets)))
    return run_chunk


SUMMARY_KEYS = ("servo_success_rate", "classification_accuracy", "mean_offset_mm", "mean_time_to_contact_s")


def summarize(records: list[dict]) -> dict:
    """The headline numbers with 95 % intervals, beside the paper's simulated column."""
    from neurojax import stats
    from robot.trial import PAPER
    s = stats.summarize(records, {"servo_success_rate": ("rate", "success"),
                                  "mean_offset_mm": stats.Metric("offset_mm", "mean", where="contact"),
                                  "mean_time_to_contact_s": stats.Metric("time_to_contact_s", "mean", where="contact"),
                                  "contact_rate": ("rate", "contact"),
                                  "bad_rate": ("rate", "bad"),
                                  "energy_mj": ("mean", "energy_mj")})
    k = sum(int(r["n_correct"]) for r in records)
    n = sum(int(r["n_classifications"]) for r in records)
    lo, hi = stats.wilson_ci(k, n)
    s["classification_accuracy"] = {"value": k / n if n else float("nan"), "ci95": [lo, hi], "n": n}
    return {"n_trials": len(records), **{key: s[key] for key in SUMMARY_KEYS},
            **{key: s[key] for key in ("contact_rate", "bad_rate", "energy_mj")},
            "paper_simulated": PAPER}


def format_table(summary: dict) -> str:
    paper = summary["paper_simulated"]
    rows = [f"{'metric':<26} {'neurojax (95% CI)':<30} {'n':>5}  paper (sim.)"]
    fmt = {"servo_success_rate": "{:.0%}", "classification_accuracy": "{:.0%}", "mean_offset_mm": "{:.1f} mm",
           "mean_time_to_contact_s": "{:.1f} s", "contact_rate": "{:.0%}", "bad_rate": "{:.0%}",
           "energy_mj": "{:.0f} mJ"}
    ptxt = {"servo_success_rate": "68% (250 trials)", "classification_accuracy": "90%",
            "mean_offset_mm": "5 mm", "mean_time_to_contact_s": "~1 min"}
    for key in SUMMARY_KEYS + ("contact_rate", "bad_rate", "energy_mj"):
        e = summary[key]
        f = fmt[key]
        val = f.format(e["value"]) if e["value"] == e["value"] else "-"
        lo, hi = e["ci95"]
        ci = f"[{f.format(lo)}, {f.format(hi)}]" if lo == lo and hi == hi else ""
        rows.append(f"{key:<26} {val + ' ' + ci:<30} {e['n']:>5}  {ptxt.get(key, '')}")
    assert set(ptxt) <= set(paper)
    return f"n_trials = {summary['n_trials']}\n" + "\n".join(rows)


def success_zones(arm):
    """f64[4, 4, 2] corners (mm, world) of where the plug's centre counts as on each socket's perimeter."""
    import numpy as np
    from robot.controller import success_half
    r = np.asarray(arm.socket_rects, np.float64)
    half = success_half(r, np.asarray(arm.spec.plug_half_xy), arm.spec.rim)
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return (r[:, None, :2] + signs[None] * half[:, None]) * 1e3


def plots(records: list[dict], loop, out: Path) -> list[Path]:
    from neurojax import plots_sweep
    from robot import socketboard
    outlines = socketboard.socket_outlines(loop.rig.scene) * 1e3
    return [plots_sweep.contact_scatter(records, outlines, out / "contacts.png", labels=socketboard.SOCKETS,
                                        zones=success_zones(loop.arm)),
            plots_sweep.success_by_target(records, out / "success_by_target.png"),
            plots_sweep.histograms(records, ["offset_mm", "time_to_contact_s"], out / "histograms.png")]


def main(args) -> int:
    from neurojax import sweep
    from robot import trial

    loop, info = build(args)
    items = make_items(args.n, args.target, args.seed, loop.pipe.classes)
    energy = None if args.no_energy else trial.make_energy_model(loop.pipe.net)
    meta = {"config": str(args.config), "robot_config": str(args.robot_config), "time_limit_s": args.time_limit,
            "numerics": loop.pipe.net.spec.numerics, "energy": energy is not None, **info}
    records = sweep.run_sweep(chunk_runner(loop, energy), items, args.out, chunk_size=args.chunk,
                              resume=args.resume, key_fields=("trial",), meta=meta)
    summary = summarize(records)
    summary["energy_note"] = ("Loihi 2 model estimate (neurojax.loihi.energy_per_trial) over the trial's "
                              "recorded spikes; trials over 400 steps are costed on every k-th step, scaled"
                              if energy is not None else "not computed (--no-energy)")
    summary["meta"] = meta
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(format_table(summary))
    written = plots(records, loop, args.out)
    if args.render is not None:
        written.append(render_strip(args, items, args.render, args.out / f"trial_{args.render}.png"))
    print("wrote " + ", ".join(str(p) for p in [args.out / "records.csv", args.out / "summary.json", *written]),
          file=sys.stderr)
    return 0


def render_strip(args, items: list[dict], k: int, path: Path, frames: int = 8) -> Path:
    """Re-run trial k (native physics: same model and random draws as either backend) and save a strip.

    Rows: robot (matplotlib side view y-z and top view x-y of the plug tip path over the board: MuJoCo
    offscreen rendering needs EGL/OSMesa, absent here), camera view (rendered at the arm's camera
    pose), input events and selective DNF spikes (each summed over the last 5 steps).
    """
    import argparse

    import jax.numpy as jnp
    import numpy as np
    from matplotlib.figure import Figure

    from robot import arm as rarm
    from robot import camera, socketboard, trial

    if not 0 <= k < len(items):
        raise ValueError(f"--render {k}: trial index must be in 0..{len(items) - 1}")
    loop, _ = build(argparse.Namespace(**{**vars(args), "backend": "native"}))
    item = items[k]
    qs: dict[int, np.ndarray] = {}

    def capture(i, t, state):
        qs[t] = np.asarray(state.qpos, float).copy()
        return state

    log = trial.run_native(loop, [item["seed"]], [item["target"]], perturb=capture)
    n = int(log.active[0].sum())
    spikes = trial.unpack(loop, log.packed[0, :n])
    steps = sorted({int(round(x)) for x in np.linspace(4, n - 1, min(frames, n))})
    tip = log.tip[0, :n] * 1e3
    fig = Figure(figsize=(2.2 * len(steps), 9.0), dpi=90)
    axes = fig.subplots(4, len(steps), squeeze=False)
    outl = socketboard.socket_outlines(loop.rig.scene) * 1e3
    bw, bh = loop.rig.scene.board.width_mm, loop.rig.scene.board.height_mm
    for j, t in enumerate(steps):
        ax = axes[0, j]
        ax.plot([-bh / 2, bh / 2], [0, 0], color="0.4", lw=3)            # board edge-on (y-z side view)
        ax.plot(tip[:t + 1, 1], tip[:t + 1, 2], color="tab:blue", lw=1)
        ax.plot(tip[t, 1], tip[t, 2], "v", color="tab:red")
        ax.set_xlim(-bh / 2 - 10, bh / 2 + 10)
        ax.set_ylim(-5, 75)
        ax.set_title(f"t = {(t + 1) * loop.arm.spec.control_dt:.2f} s", fontsize=8)
        ax.set_xlabel("y (mm)", fontsize=7)
        ax = axes[1, j]
        for poly in outl:
            ax.fill(poly[:, 0], poly[:, 1], fill=False, color="0.4", lw=0.8)
        ax.add_patch(__import__("matplotlib.patches", fromlist=["Rectangle"]).Rectangle(
            (-bw / 2, -bh / 2), bw, bh, fill=False, color="0.6"))
        ax.plot(tip[:t + 1, 0], tip[:t + 1, 1], color="tab:blue", lw=1)
        ax.plot(tip[t, 0], tip[t, 1], "+", color="tab:red")
        ax.set_aspect("equal")
        ax.set_xlim(-bw / 2 - 5, bw / 2 + 5)
        ax.set_ylim(-bh / 2 - 5, bh / 2 + 5)
        q = qs.get(t, qs[max(qs)])
        kin = rarm.forward_kinematics(loop.arm, q)
        pose = camera.Pose(jnp.asarray(kin.cam_pos, jnp.float32),
                           jnp.asarray(kin.cam_mat * np.array([1.0, -1.0, -1.0]), jnp.float32))
        axes[2, j].imshow(np.asarray(camera.render(loop.board, loop.cam, pose)), cmap="gray")
        lo = max(0, t - 4)
        axes[3, j].imshow(spikes["input"][lo:t + 1].sum(0) + 0, cmap="magma")
        sel = spikes["selective"][lo:t + 1].sum(0)
        axes[3, j].contour(sel, levels=[0.5], colors="cyan", linewidths=0.8)
    for ax in axes[2:].ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    for r, name in enumerate(["robot: side (z vs y, mm)", "robot: top (tip path)", "camera view",
                              "events (+ selective DNF, cyan)"]):
        axes[r, 0].set_ylabel(name, fontsize=7)
    rec = trial.record(loop, log, 0, item["target"])
    fig.suptitle(f"trial {k}: target {item['target']}, seed {item['seed']}, success {rec['success']}, "
                 f"visited {rec['visited']}, contact {rec['contact_socket'] or '-'}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
