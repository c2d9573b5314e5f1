"""Closed-loop trial runs: one typed config -> the Env, trial items, the batched chunk runner, summary, figures."""
from __future__ import annotations

import dataclasses
import json
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from robot.world import RIG_SECTIONS, ROBOT_SECTIONS



@dataclasses.dataclass(frozen=True)
class Overrides:
    """Dotted `key=value` overrides for each config a trial reads."""
    pipeline: tuple[str, ...] = ()
    robot: tuple[str, ...] = ()
    rig: tuple[str, ...] = ()

    @classmethod
    def route(cls, sets) -> "Overrides":
        """Sort `--set` values by the config that has their section (robot/world.py): rig, robot, else pipeline."""
        pipe, robot, rig = [], [], []
        for s in sets:
            section = s.split("=", 1)[0].split(".", 1)[0].strip()
            (rig if section in RIG_SECTIONS else robot if section in ROBOT_SECTIONS else pipe).append(s)
        return cls(tuple(pipe), tuple(robot), tuple(rig))

    def __add__(self, other: "Overrides") -> "Overrides":
        return Overrides(self.pipeline + other.pipeline, self.robot + other.robot, self.rig + other.rig)


@dataclasses.dataclass(frozen=True)
class TrialsConfig:
    """Everything that decides how closed-loop trials are built (not which trials run)."""
    backend: str = "auto"              # auto: mjx if a GPU is present, else native
    rig: str = "auto"                  # auto: cpu on the native backend, full on mjx
    numerics: str | None = None        # None: the pipeline config's run.numerics
    time_limit_s: float = 60.0
    pipeline_config: Path | None = None
    robot_config: Path | None = None
    overrides: Overrides = Overrides()
    insertion_s: float | None = None   # search after the first contact for up to this long (s; holes on)


def pick_backend(name: str) -> str:
    import jax
    if name != "auto":
        return name
    return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"


def pick_rig(name: str, backend: str) -> str:
    """The rig of a run: `name`, or for "auto" the CPU rig on the native backend and the full rig on MJX."""
    return name if name != "auto" else ("cpu" if backend == "native" else "full")


def build_env(cfg: TrialsConfig):
    """Host side: the configs, the arm, the pipeline and the Env of a trials run, plus what was chosen."""
    from neurojax.experiments.env import make_env, servo_point
    from neurojax.experiments.home_pose import RIGS, load_rig
    from neurojax.paper import build_pipeline, load_config
    from robot import arm as rarm

    backend = pick_backend(cfg.backend)
    robot_set = (*cfg.overrides.robot, "insertion.enabled=true") if cfg.insertion_s is not None else cfg.overrides.robot
    rig_name = pick_rig(cfg.rig, backend)
    rig = load_rig(RIGS[rig_name], cfg.overrides.rig)
    rcfg = rarm.load_config(cfg.robot_config, [f"backend={json.dumps(backend)}", *robot_set])
    arm = rarm.make_arm(rcfg, rig)
    pcfg = load_config(cfg.pipeline_config, list(cfg.overrides.pipeline))
    if not any(s.split("=", 1)[0].strip() == "actor.z_centre" for s in cfg.overrides.pipeline):
        r, c = servo_point(arm, rig)
        pcfg = dataclasses.replace(pcfg, actor=dataclasses.replace(pcfg.actor, z_centre=(round(r, 2), round(c, 2))))
    if cfg.numerics:
        pcfg = dataclasses.replace(pcfg, run=dataclasses.replace(pcfg.run, numerics=cfg.numerics))
    env = make_env(arm, build_pipeline(pcfg), rig, cfg.time_limit_s,
                   cfg.insertion_s if backend == "mjx" else None)
    return env, {"backend": backend, "rig": rig_name, "pipeline_set": list(cfg.overrides.pipeline),
                  "robot_set": list(cfg.overrides.robot), "rig_set": list(cfg.overrides.rig),
                  "z_centre": list(pcfg.actor.z_centre), "vibration": vibration_label(arm.spec.ctrl, rig.tremor)}


def vibration_label(ctrl, tremor) -> str:
    """What shakes the camera in a run (meta.json "vibration"): the physics' force model and the rig's tremor."""
    forces = (f"vibrator {ctrl.vibrator_force[0]:g}/{ctrl.vibrator_force[1]:g} N at {ctrl.vibrator_hz:g} Hz"
              if ctrl.vibration == "vibrator" else f"white forces {ctrl.vibration_std[0]:g}/{ctrl.vibration_std[1]:g} N")
    with_tremor = ctrl.vibration == "white" and tremor.amplitude_mm
    return forces + (f" + tremor {tremor.amplitude_mm:g} mm at {tremor.freq_hz:g} Hz" if with_tremor else "")


def make_items(n: int, target: str, seed: int, classes) -> list[dict]:
    """Trial k: seed + k, the given target or one drawn (from `seed`) per trial."""
    import numpy as np
    if n < 1:
        raise ValueError(f"--n must be >= 1, got {n}")
    if target != "random" and target not in classes:
        raise ValueError(f"--target {target!r}; allowed: random, {', '.join(classes)}")
    rng = np.random.default_rng(seed)
    return [{"trial": k, "seed": seed + k, "target": target if target != "random" else str(rng.choice(classes))}
            for k in range(n)]


def chunk_runner(env, energy=None, perturb=None, insertion_s: float | None = None):
    """run_chunk for `sweeps.store.run_sweep`: a list of items -> one record per item (one batch).

    With `insertion_s` each trial goes on after its first contact with the insertion search
    (native: `closed_loop.run_native_insertion`; MJX: inside the step, `env.search_steps`) and its
    record gains the insertion fields.
    """
    from neurojax.experiments import closed_loop as trial

    def run_chunk(items):
        seeds, targets = [it["seed"] for it in items], [it["target"] for it in items]
        kw = {"perturb": perturb} if perturb is not None else {}
        if insertion_s is not None and env.arm.spec.backend == "native":
            log, ins = trial.run_native_insertion(env, seeds, targets, insertion_s, **kw)
            with ThreadPoolExecutor(max(1, min(len(targets), os.cpu_count() or 1))) as pool:
                return list(pool.map(lambda it: {**trial.record(env, log, *it, energy),
                                                 **trial.insertion_record(ins, it[0])}, enumerate(targets)))
        if env.arm.spec.backend == "mjx":
            t0 = time.perf_counter()
            kw["progress"] = lambda t, total, ended: print(
                f"  step {t}/{total}: {ended}/{len(items)} trials ended, {time.perf_counter() - t0:.1f} s",
                flush=True)
        log = trial.run_batch(env, seeds, targets, **kw)
        extra = ((lambda i, t: trial.insertion_record([trial.insertion_from_log(env, log, i, t)], 0))
                 if insertion_s is not None else (lambda i, t: {}))
        with ThreadPoolExecutor(max(1, min(len(targets), os.cpu_count() or 1))) as pool:  # numpy frees the GIL
            return list(pool.map(lambda it: {**trial.record(env, log, *it, energy), **extra(*it)}, enumerate(targets)))
    return run_chunk


# summary key -> record field of each success rule: the paper's (the plug's footprint touches the
# target's perimeter at the first contact), the plug centre inside the painted outline, within 4 mm
SUCCESS_RULES = {"servo_success_rate": "success", "servo_success_rate_outline": "success_outline",
                 "servo_success_rate_4mm": "success_4mm"}
SUMMARY_KEYS = (*SUCCESS_RULES, "classification_accuracy", "mean_offset_mm", "offset_success_mm",
                "mean_time_to_contact_s")
EXTRA_KEYS = ("contact_rate", "bad_rate", "energy_mj")
INSERTION_KEYS = ("insertion_success_rate", "insertion_success_rate_servo", "mean_insertion_time_s",
                  "peak_force_n")


def summarize(records: list[dict]) -> dict:
    """The headline numbers with 95 % intervals (overall and, for the success rules, per target),
    beside the paper's simulated column. A pure function of the records."""
    from neurojax.experiments import stats
    from neurojax.experiments.closed_loop import PAPER
    rules = {key: ("rate", field) for key, field in SUCCESS_RULES.items()}
    s = stats.summarize(records, {**rules,
                                  "mean_offset_mm": stats.Metric("offset_mm", "mean", where="contact"),
                                  "offset_success_mm": stats.Metric("offset_mm", "mean", where="success"),
                                  "mean_time_to_contact_s": stats.Metric("time_to_contact_s", "mean", where="contact"),
                                  "contact_rate": ("rate", "contact"),
                                  "bad_rate": ("rate", "bad"),
                                  "energy_mj": ("mean", "energy_mj")})
    s["classification_accuracy"] = classification_cell(records)
    if records and "inserted" in records[0]:
        s.update(stats.summarize(records, {
            "insertion_success_rate": ("rate", "inserted"),
            "insertion_success_rate_servo": stats.Metric("inserted", "rate", where="success"),
            "mean_insertion_time_s": stats.Metric("insertion_time_s", "mean", where="inserted"),
            "peak_force_n": stats.Metric("peak_force_n", "mean", where="contact")}))
    return {"n_trials": len(records), **{key: s[key] for key in SUMMARY_KEYS},
            **{key: s[key] for key in EXTRA_KEYS}, **{key: s[key] for key in INSERTION_KEYS if key in s},
            "by_target": {g: {**cells, "classification_accuracy": classification_cell(
                              [r for r in records if r.get("target") == g])}
                          for g, cells in stats.summarize(records, rules, by="target").items()},
            "paper_simulated": PAPER}


def classification_cell(records: list[dict]) -> dict:
    """In-loop classification: the read-out's right answers over all its answers during the search
    (pooled over trials), with a Wilson 95 % interval."""
    from neurojax.experiments import stats
    k = sum(int(r["n_correct"]) for r in records)
    n = sum(int(r["n_classifications"]) for r in records)
    lo, hi = stats.wilson_ci(k, n) if n >= stats.MIN_N else (float("nan"), float("nan"))
    return {"value": k / n if n else float("nan"), "ci95": [lo, hi], "n": n}


def format_table(summary: dict) -> str:
    rows = [f"{'metric':<26} {'neurojax (95% CI)':<30} {'n':>5}  paper (sim.)"]
    fmt = {**{key: "{:.0%}" for key in SUCCESS_RULES}, "classification_accuracy": "{:.0%}",
           "mean_offset_mm": "{:.1f} mm", "offset_success_mm": "{:.1f} mm",
           "mean_time_to_contact_s": "{:.1f} s", "contact_rate": "{:.0%}", "bad_rate": "{:.0%}",
           "energy_mj": "{:.0f} mJ", "insertion_success_rate": "{:.0%}", "insertion_success_rate_servo": "{:.0%}",
           "mean_insertion_time_s": "{:.1f} s", "peak_force_n": "{:.1f} N"}
    from neurojax.paper import reference
    ptxt = reference.trials_text()
    for key in SUMMARY_KEYS + EXTRA_KEYS + tuple(k for k in INSERTION_KEYS if k in summary):
        e = summary[key]
        f = fmt[key]
        val = f.format(e["value"]) if e["value"] == e["value"] else "-"
        lo, hi = e["ci95"]
        ci = f"[{f.format(lo)}, {f.format(hi)}]" if lo == lo and hi == hi else ""
        rows.append(f"{key:<26} {val + ' ' + ci:<30} {e['n']:>5}  {ptxt.get(key, '')}")
    return f"n_trials = {summary['n_trials']}\n" + "\n".join(rows)


def success_zones(arm):
    """f64[4, 4, 2] corners (mm, world) of where the plug's centre counts as on each socket's perimeter."""
    import numpy as np
    from robot.controller import success_half
    r = np.asarray(arm.socket_rects, np.float64)
    half = success_half(r, np.asarray(arm.spec.plug_half_xy), arm.spec.rim)
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return (r[:, None, :2] + signs[None] * half[:, None]) * 1e3


def success_circles(arm):
    """f64[4, 3] (x, y, radius) in mm, world: where the plug's centre counts under the 4 mm rule."""
    import numpy as np
    r = np.asarray(arm.socket_rects, np.float64)
    return np.column_stack([r[:, :2] * 1e3, np.full(len(r), arm.spec.ctrl.success_radius * 1e3)])


def plots(records: list[dict], env, out: Path) -> list[Path]:
    """contacts.png (the three success zones: perimeter dashed, painted outline, 4 mm circle),
    success_by_target.png and histograms.png of a trials folder."""
    from neurojax.experiments import record_plots as plots_sweep
    from robot import socketboard
    outlines = socketboard.socket_outlines(env.rig.scene) * 1e3
    radius = env.arm.spec.ctrl.success_radius * 1e3
    return [plots_sweep.contact_scatter(records, outlines, out / "contacts.png", labels=socketboard.SOCKETS,
                                        zones=success_zones(env.arm), zone_label="perimeter rule (paper)",
                                        outline_label="outline rule", circles=success_circles(env.arm),
                                        circle_label=f"{radius:g} mm rule"),
            plots_sweep.success_by_target(records, out / "success_by_target.png"),
            plots_sweep.histograms(records, ["offset_mm", "time_to_contact_s"], out / "histograms.png")]


def provenance(cfg: TrialsConfig, sets) -> dict:
    """`provenance.collect` of a trials run: its three config files, classifier weights and every --set."""
    from neurojax.experiments import provenance as prov
    from neurojax.paper import load_config
    weights = load_config(cfg.pipeline_config, list(cfg.overrides.pipeline)).classifier.weights
    return prov.collect({"paper.toml": cfg.pipeline_config, "robot.toml": cfg.robot_config, "scene.toml": None},
                        weights, list(sets))


def render_strip(cfg: TrialsConfig, items: list[dict], k: int, path: Path, frames: int = 8) -> Path:
    """Re-run trial k (native physics: same model and random draws as either backend) and save a strip.

    Rows: robot (matplotlib side view y-z and top view x-y of the plug tip path over the board: MuJoCo
    offscreen rendering needs EGL/OSMesa, absent here), camera view (rendered at the arm's camera
    pose), input events and selective DNF spikes (each summed over the last 5 steps).
    """
    import jax.numpy as jnp
    import numpy as np
    from matplotlib.figure import Figure

    from robot import arm as rarm
    from robot import camera, socketboard
    from neurojax.experiments import closed_loop as trial

    if not 0 <= k < len(items):
        raise ValueError(f"--render {k}: trial index must be in 0..{len(items) - 1}")
    env, _ = build_env(dataclasses.replace(cfg, backend="native"))
    item = items[k]
    qs: dict[int, np.ndarray] = {}

    def capture(i, t, state):
        qs[t] = np.asarray(state.qpos, float).copy()
        return state

    log = trial.run_native(env, [item["seed"]], [item["target"]], perturb=capture)
    n = int(log.active[0].sum())
    spikes = trial.unpack(env, log.packed[0, :n])
    steps = sorted({int(round(x)) for x in np.linspace(4, n - 1, min(frames, n))})
    tip = log.tip[0, :n] * 1e3
    fig = Figure(figsize=(2.2 * len(steps), 9.0), dpi=90)
    axes = fig.subplots(4, len(steps), squeeze=False)
    outl = socketboard.socket_outlines(env.rig.scene) * 1e3
    bw, bh = env.rig.scene.board.width_mm, env.rig.scene.board.height_mm
    for j, t in enumerate(steps):
        ax = axes[0, j]
        ax.plot([-bh / 2, bh / 2], [0, 0], color="0.4", lw=3)            # board edge-on (y-z side view)
        ax.plot(tip[:t + 1, 1], tip[:t + 1, 2], color="tab:blue", lw=1)
        ax.plot(tip[t, 1], tip[t, 2], "v", color="tab:red")
        ax.set_xlim(-bh / 2 - 10, bh / 2 + 10)
        ax.set_ylim(-5, 75)
        ax.set_title(f"t = {(t + 1) * env.arm.spec.control_dt:.2f} s", fontsize=8)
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
        kin = rarm.forward_kinematics(env.arm, q)
        pose = camera.Pose(jnp.asarray(kin.cam_pos, jnp.float32),
                           jnp.asarray(kin.cam_mat, jnp.float32))
        axes[2, j].imshow(np.asarray(camera.render(env.board, env.cam, pose)), cmap="gray")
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
    rec = trial.record(env, log, 0, item["target"])
    fig.suptitle(f"trial {k}: target {item['target']}, seed {item['seed']}, success {rec['success']}, "
                 f"visited {rec['visited']}, contact {rec['contact_socket'] or '-'}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
