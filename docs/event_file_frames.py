"""Draw docs/img/event_file_frames.png: an event file's bins pooled to 80x80 (top) and its input spikes (bottom).

Usage: python docs/event_file_frames.py [FILE] [--scene rig_cpu.toml] [--bins 6] [--seed 0]
FILE defaults to tests/data/home_cpu_seed0.raw (the CPU rig's home pose, written by neurojax camera's writer).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import jax
import numpy as np

from neurojax.bridges import event_files
from neurojax.experiments import home_pose as home
from robot import dvs

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("file", nargs="?", type=Path, default=ROOT / "tests" / "data" / "home_cpu_seed0.raw")
    ap.add_argument("--scene", default="rig_cpu.toml", help="rig whose dvs section bins and pools the file")
    ap.add_argument("--bins", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0, help="seed of the rate code, as neurojax run --seed")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "event_file_frames.png")
    a = ap.parse_args()
    rig = home.load_rig(a.scene)
    binned = event_files.load_binned(a.file, event_files.EventFileOptions(), rig.dvs.bin_ms, a.bins)
    counts = event_files.counts(binned, 0, a.bins)
    params = dvs.make_params(rig.dvs, binned.height, binned.width)
    pooled = np.asarray(params.pool_rows) @ counts.astype(np.float32) @ np.asarray(params.pool_cols).T
    start, advance = home.recorded_event_stream(rig, binned)
    spikes = advance(start(jax.random.PRNGKey(a.seed)), a.bins)[1]

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, a.bins, figsize=(2.0 * a.bins, 4.4), dpi=110, squeeze=False)
    for i in range(a.bins):
        top = axes[0, i].imshow(pooled[i], cmap="gray_r", vmin=0, vmax=rig.dvs.spike_saturation,
                                interpolation="nearest")
        axes[0, i].set_title(f"bin {i}: {int(counts[i].sum())} events", fontsize=7)
        axes[1, i].imshow(np.asarray(spikes[i]), cmap="gray_r", vmin=0, vmax=1, interpolation="nearest")
        axes[1, i].set_title(f"{int(spikes[i].sum())} input spikes", fontsize=7)
    for ax in axes.ravel():
        ax.axis("off")
    fig.colorbar(top, ax=axes[0].tolist(), shrink=0.8, label="mean events per pixel")
    fig.suptitle(f"{a.file.name}: {binned.width}x{binned.height} events in {rig.dvs.bin_ms:g} ms bins, "
                 "pooled to 80x80 (top) and rate-coded (bottom)", fontsize=8)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, bbox_inches="tight")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
