"""Draws docs/img/servo_gate.png: one Ethernet trial's descent with the 13 px gate throughout and with the servo gate.

Each column sums 25 steps of the closed loop (native backend, CPU rig, configs/paper.toml, development seed
620013): top the input events with the selective peak's outline (red) and the servo point (blue cross),
below the relational select field that the actor's centre neurons count.

    python docs/servo_gate_figure.py
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neurojax.experiments import closed_loop as trial  # noqa: E402
from neurojax.experiments import trials as cmd  # noqa: E402

SEED, TARGET = 620013, "ethernet"
VARIANTS = {"gate 13 px throughout": ["relational.servo_gate_radius=0"], "servo gate 24 px (shipped)": []}
FRACTIONS = (0.35, 0.6, 0.8, 1.0)   # of the trial's steps after the EB2 onset


def fields(sets: list[str]):
    args = cmd.TrialsConfig(backend="native", rig="cpu", time_limit_s=30.0, overrides=cmd.Overrides.route(sets))
    env, meta = cmd.build_env(args)
    log = trial.run_native(env, [SEED], [TARGET])
    rec = trial.record(env, log, 0, TARGET)
    n = rec["steps"]
    sp = trial.unpack(env, log.packed[0, :n])
    shape = env.labels.shape
    return ({k: sp[k].reshape(n, *shape) for k in ("input", "selective", "select")}, rec, meta["z_centre"])


def main(out: Path = Path(__file__).parent / "img" / "servo_gate.png") -> None:
    fig, ax = plt.subplots(4, len(FRACTIONS), figsize=(2.6 * len(FRACTIONS), 10.8))
    for v, (title, sets) in enumerate(VARIANTS.items()):
        f, rec, (r0, c0) = fields(sets)
        n, e = rec["steps"], rec["eb2_onset_step"] or 0
        for j, q in enumerate(FRACTIONS):
            t = min(int(e + q * (n - e)), n - 25)
            top, bottom = ax[2 * v, j], ax[2 * v + 1, j]
            top.imshow(f["input"][t:t + 25].sum(0), cmap="gray_r")
            top.contour(f["selective"][t:t + 25].sum(0) > 0, levels=[0.5], colors="r", linewidths=1)
            bottom.imshow(f["select"][t:t + 25].sum(0), cmap="gray_r")
            for a in (top, bottom):
                a.plot(c0, r0, "b+", ms=12, mew=2)
                a.set_xticks([]), a.set_yticks([])
            top.set_title(f"steps {t}-{t + 24}", fontsize=9)
        ax[2 * v, 0].set_ylabel(f"{title}\ninput + peak", fontsize=9)
        ax[2 * v + 1, 0].set_ylabel(f"landed {rec['offset_mm']:.1f} mm off\nselect field", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
