"""Draws docs/img/insertion_actor_paths.png: the shipped spiking insertion actor's search path per target.

Each panel: the holes' offsets from the first contact of the servo successes of development trials
(docs/results/insertion_dev64 and docs/results/classifier_inloop/seeds500000), the plug's capture square
(+-2 mm: the plug opening plus 2 mm clearance) around the origin, and the path the actor's tip target
takes from the impact point over 30 s at a steady 3 N push (its kinematic model: the target integrates
the decoded velocity; the float model, which spikes as the fixed-point network does).

    python docs/insertion_actor_figure.py [--weights NPZ --out PNG]

Prints each target's mean speed along its path and its distance from the impact point at 30 s.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neurojax.experiments.insertion_training import landing_offsets  # noqa: E402
from neurojax.paper import insertion_actor as ia  # noqa: E402
from robot import camera, socketboard  # noqa: E402
from robot.socketboard import SOCKETS  # noqa: E402

ROOT = Path(__file__).parent
RECORDS = [ROOT / "results/insertion_dev64/records.csv", ROOT / "results/classifier_inloop/seeds500000/records.csv"]


def paths(w: ia.Weights, seconds: float = 30.0, dt: float = 0.02) -> np.ndarray:
    """Tip target paths f[4, T, 2] (mm) of the actor for each target at a 3 N push."""
    cfg, p = w.model, ia.float_params(w)

    @jax.jit
    def one(target):
        def body(x, _):
            v = ia.act(cfg, p, x, jnp.float32(3.0), target)
            x = x + v[:2] * dt
            return x, x
        return jax.lax.scan(body, jnp.zeros(2), None, length=int(seconds / dt))[1]
    return np.stack([np.asarray(one(jnp.int32(t))) for t in range(len(SOCKETS))])


def main(out: Path = ROOT / "img" / "insertion_actor_paths.png", weights: Path | None = None) -> None:
    centres = socketboard.socket_centres(camera.load_rig().scene) * 1e3
    tg, off = landing_offsets(RECORDS, centres)
    xy = paths(ia.load_weights(weights))
    for name, p in zip(SOCKETS, xy):
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1).mean() / 0.02
        print(f"{name}: mean speed {speed:.1f} mm/s, {np.hypot(*p[-1]):.1f} mm from the impact point at 30 s")
    fig, axes = plt.subplots(1, 4, figsize=(14, 4.3), dpi=120, sharex=True, sharey=True)
    for k, (ax, name) in enumerate(zip(axes, SOCKETS)):
        ax.plot(xy[k, :, 0], xy[k, :, 1], "-", color="tab:blue", lw=0.7, label="actor's path, 30 s")
        o = off[tg == k]
        ax.plot(o[:, 0], o[:, 1], "o", ms=3, color="tab:red", label="hole offset of a landing")
        ax.add_patch(plt.Rectangle((-2, -2), 4, 4, fill=False, ec="k", lw=0.6))
        ax.set_title(f"{name} ({len(o)} landings)", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x from impact (mm)")
    axes[0].set_ylabel("y from impact (mm)")
    axes[0].legend(fontsize=7, loc="lower left")
    lim = 1.1 * max(np.abs(off).max(), np.abs(xy).max())
    axes[0].set_xlim(-lim, lim)
    axes[0].set_ylim(-lim, lim)
    fig.suptitle("spiking insertion actor: search paths and where the holes were", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=Path, default=None, help="actor weights (default: the shipped ones)")
    ap.add_argument("--out", type=Path, default=ROOT / "img" / "insertion_actor_paths.png")
    a = ap.parse_args()
    main(a.out, a.weights)
