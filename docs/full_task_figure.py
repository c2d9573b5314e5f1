"""Draws docs/img/full_task.png: one whole trial, home pose -> socket found -> servo -> contact -> plug in.

One closed-loop trial on the native backend (CPU rig, development seed), continued after its first
contact by the insertion actor (`--insertion` of `neurojax trials`, plug-sized openings, the spiking
actor by default). Top: what the pipeline sees at four moments (input events over 10 steps, the
selective DNF's spikes outlined). Middle: the plug tip's height over the whole trial with its phases,
and the FT push during the insertion. Bottom: the tip's path over the board, and the insertion's path
over the target's hole.

    python docs/full_task_figure.py [--seed 300001] [--target hdmi] [--policy spiking]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from neurojax.experiments import closed_loop as trial  # noqa: E402
from neurojax.experiments import trials as cmd  # noqa: E402
from neurojax.experiments.seeds import check_development_seeds  # noqa: E402
from robot.socketboard import SOCKETS  # noqa: E402

PHASES = (("home-pose search (EB1)", "#e8eef7"), ("servo (EB2)", "#eaf5e6"), ("insertion", "#fbeee0"))


def run(seed: int, target: str, policy: str, seconds: float):
    """The trial's Env, its record, spikes per population and its insertion result."""
    sets = ['insertion.opening="plug"', f'insertion.policy="{policy}"']
    env, _ = cmd.build_env(cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=seconds, insertion_s=seconds,
                                            overrides=cmd.Overrides.route(sets)))
    log, ins = trial.run_native_insertion(env, [seed], [target], seconds)
    rec = {**trial.record(env, log, 0, target), **trial.insertion_record(ins, 0)}
    n = rec["steps"]
    return env, rec, trial.unpack(env, log.packed[0, :n]), log.tip[0, :n], ins[0]


def snapshot(ax, spikes, t: int, title: str, labels=None) -> None:
    """Input events of the 10 steps up to t (grey) and the selective DNF's spikes (red contour)."""
    lo = max(0, t - 10)
    ev = spikes["input"][lo:t].sum(0)
    sel = spikes["selective"][lo:t].sum(0)
    ax.imshow(ev, cmap="Greys", vmin=0, vmax=max(1, ev.max()), origin="upper")
    if sel.any():
        ax.contour(sel > 0, levels=[0.5], colors="tab:red", linewidths=1.2)
    if labels is not None:
        ax.contour(labels, levels=np.arange(len(SOCKETS)) + 0.5, colors="tab:blue", linewidths=0.4, alpha=0.5)
    ax.set_title(title, fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=300001, help="development trial seed")
    ap.add_argument("--target", default="hdmi", choices=SOCKETS)
    ap.add_argument("--policy", default="spiking", choices=["spiking", "classical"])
    ap.add_argument("--seconds", type=float, default=30.0, help="time limit of the servo and of the insertion")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "img" / "full_task.png")
    a = ap.parse_args()
    check_development_seeds([a.seed], "--seed")
    env, rec, sp, tip, ins = run(a.seed, a.target, a.policy, a.seconds)
    dt = env.arm.spec.control_dt
    n = rec["steps"]
    cos, eb2 = rec["eb1_cos_step"], rec["eb2_onset_step"]
    print({k: rec[k] for k in ("contact_socket", "success", "offset_mm", "time_to_contact_s", "inserted",
                               "insertion_time_s", "peak_force_n", "eb1_cos_step", "eb2_onset_step", "steps")})

    fig = plt.figure(figsize=(11, 9.5), dpi=110)
    gs = fig.add_gridspec(3, 4, height_ratios=[1.0, 0.9, 1.3], hspace=0.45, wspace=0.3)
    moments = [(20, "home pose, search", env.labels), (cos if cos > 0 else 60, "target selected (EB1 CoS)", None),
               ((max(eb2, 0) + n) // 2, "servo", None), (n - 1, "before contact", None)]
    for j, (t, title, lab) in enumerate(moments):
        snapshot(fig.add_subplot(gs[0, j]), sp, int(t), f"{title}, {t * dt:.1f} s", lab)

    t_servo = np.arange(1, n + 1) * dt
    t_ins = t_servo[-1] + np.arange(1, len(ins.tip) + 1) * dt
    ax = fig.add_subplot(gs[1, :2])
    bounds = [0.0, (eb2 if eb2 > 0 else n) * dt, t_servo[-1], t_ins[-1] if len(t_ins) else t_servo[-1]]
    for (name, colour), lo, hi in zip(PHASES, bounds[:-1], bounds[1:]):
        ax.axvspan(lo, hi, color=colour, lw=0, label=name)
    ax.plot(np.concatenate([t_servo, t_ins]), np.concatenate([tip[:, 2], ins.tip[:, 2]]) * 1e3, color="k", lw=1)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("trial time (s)", fontsize=8)
    ax.set_ylabel("tip height above board (mm)", fontsize=8)
    ax.set_title(f"seed {a.seed}, target {a.target}: contact on {rec['contact_socket']} at "
                 f"{rec['time_to_contact_s']:.1f} s, {rec['offset_mm']:.1f} mm from its centre", fontsize=9)

    ax = fig.add_subplot(gs[1, 2:])
    ax.plot(t_ins - t_servo[-1], ins.tip[:, 2] * 1e3, color="k", lw=1)
    ax.axhline(-env.arm.spec.insertion.insert_depth * 1e3, color="k", lw=0.6, ls=":")
    ax.set_xlabel("time since first contact (s)", fontsize=8)
    ax.set_ylabel("tip height (mm); dotted: inserted", fontsize=8)
    f = ax.twinx()
    f.plot(t_ins - t_servo[-1], ins.push, color="tab:orange", lw=0.8)
    f.axhline(env.arm.spec.insertion.max_force, color="tab:orange", lw=0.6, ls="--")
    f.set_ylim(0, 1.2 * max(env.arm.spec.insertion.max_force, float(np.max(ins.push, initial=0.0))))
    f.set_ylabel("FT push (N); dashed: force limit", fontsize=8, color="tab:orange")
    state = f"inserted after {rec['insertion_time_s']:.1f} s" if rec["inserted"] else "not inserted"
    ax.set_title(f"insertion ({a.policy} actor): {state}, peak push {rec['peak_force_n']:.1f} N", fontsize=9)

    holes = np.asarray(env.arm.spec.holes) * 1e3
    ax = fig.add_subplot(gs[2, :2])
    for k, (cx, cy, sx, sy) in enumerate(holes):
        ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, fill=False, lw=1,
                               ec="tab:red" if SOCKETS[k] == a.target else "0.4"))
        ax.text(cx, cy + sy / 2 + 1.5, SOCKETS[k], ha="center", fontsize=7)
    sc = ax.scatter(tip[:, 0] * 1e3, tip[:, 1] * 1e3, c=t_servo, s=2, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="time (s)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)", fontsize=8)
    ax.set_ylabel("y (mm)", fontsize=8)
    ax.set_title("plug tip over the board (openings as modelled), servo", fontsize=9)

    ax = fig.add_subplot(gs[2, 2:])
    cx, cy, sx, sy = holes[SOCKETS.index(a.target)]
    ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, fill=False, lw=1, ec="tab:red"))
    path = np.concatenate([tip[-1:], ins.tip]) * 1e3
    ax.plot(path[:, 0], path[:, 1], color="tab:orange", lw=0.8)
    ax.plot(*path[0, :2], "kx", label="first contact")
    ax.plot(*path[-1, :2], "o", color="tab:orange", ms=4, label="end")
    ax.set_aspect("equal")
    ax.set_xlim(cx - sx, cx + sx)
    ax.set_ylim(cy - sy, cy + sy)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_xlabel("x (mm)", fontsize=8)
    ax.set_title(f"insertion path over the {a.target} opening (plug footprint + clearance)", fontsize=9)
    fig.savefig(a.out, bbox_inches="tight")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
