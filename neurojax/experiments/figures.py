"""The paper's Figure 6 analogue: when each component spikes, with voltage snapshots of the fields."""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROWS = ("input", "selective", "inhibitor", "memory", "gate", "select", "gated", "cls_out", "readout", "match",
        "nonmatch", "eb1_intention", "eb1_cos", "eb1_cod", "precondition", "eb2_intention", "eb2_cos",
        "descend", "actor")


def raster(spikes: dict[str, np.ndarray], images: dict[str, np.ndarray], moments: list[tuple[str, int]],
           path: str | Path, title: str = "") -> Path:
    """Spike count per step of every component (a row each) and snapshots of the fields at `moments`.

    spikes: name -> bool[T, ...]; images: field name -> [T, H, W] (v of the DNFs, recent spike counts
    of the input and gated fields); moments: (label, step) pairs, 1-based, drawn as lines and snapshots.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in ROWS if r in spikes]
    T = spikes[rows[0]].shape[0]
    snaps = [(label, t) for label, t in moments if t is not None and 1 <= t <= T]
    snaps = snaps if len(snaps) <= 7 else snaps[:5] + snaps[-2:]  # keep the ending (CoS, EB2 on)
    fields = [f for f in ("input", "selective", "memory", "gated") if f in images]
    fig = plt.figure(figsize=(14, 6 + 1.6 * len(fields)), dpi=110)
    grid = fig.add_gridspec(1 + len(fields), max(len(snaps), 1), height_ratios=[6] + [1.6] * len(fields))
    ax = fig.add_subplot(grid[0, :])
    t = np.arange(1, T + 1)
    for i, name in enumerate(rows):
        s = spikes[name].reshape(T, -1)
        active = s.any(axis=1)
        frac = s.sum(axis=1) / s.shape[1]
        ax.scatter(t[active], np.full(active.sum(), i), s=6 + 30 * np.sqrt(frac[active]), marker="|",
                   color=f"C{i % 10}")
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, T + 1)
    ax.set_xlabel("time step (20 ms of events each)")
    ax.set_title(title or "pipeline activity (a row spikes when any of its neurons does)", fontsize=10)
    for label, step in snaps:
        ax.axvline(step, color="0.6", lw=0.6, ls="--")
        ax.text(step, -0.8, label, rotation=30, fontsize=7, ha="left", va="bottom")
    for r, field in enumerate(fields):
        for c, (label, step) in enumerate(snaps):
            a = fig.add_subplot(grid[1 + r, c])
            v = images[field][step - 1]
            a.imshow(v, cmap="magma", interpolation="nearest", vmin=min(v.min(), 0), vmax=max(v.max(), 1))
            a.set_xticks([])
            a.set_yticks([])
            if c == 0:
                a.set_ylabel(field, fontsize=8)
            if r == 0:
                a.set_title(f"{label} (t={step})", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
