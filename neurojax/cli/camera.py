"""`neurojax camera`: render the socketboard at the home pose, sense a few vibrating DVS bins, count events per socket."""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, help="folder for the PNGs and camera_summary.json")
    parser.add_argument("--config", type=Path, default=None, help="scene TOML (default configs/scene.toml)")
    parser.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                        help="override config values, e.g. --set dvs.c_on=0.3 camera.focal_px=600")
    parser.add_argument("--seed", type=int, default=0, help="PRNG seed (tremor phase, mismatch, noise)")
    parser.add_argument("--bins", type=int, default=5, help="number of 20 ms event bins")
    parser.add_argument("--events-format", choices=EVENT_FILES, default="aedat4",
                        help="format of the 640x480 events written to --out (events.aedat4 or, for evt3, "
                             "events.raw; needs neurojax[events]); none writes no event file")
    parser.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")


OUTPUTS = ("board.png", "events_full.png", "events_80.png", "camera_summary.json")
EVENT_FILES = {"aedat4": "events.aedat4", "evt3": "events.raw", "none": None}  # --events-format -> file in --out
STRIP_BINS = 8  # bins drawn in events_full.png and events_80.png


def _save_pngs(out: Path, board_img, full, small, boxes, names) -> None:
    """Write board.png (with socket boxes), events_full.png and events_80.png strips."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
    ax.imshow(board_img, cmap="gray", vmin=0.0, vmax=1.0)
    for (x0, y0, x1, y1), name in zip(boxes, names):
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="tab:red", lw=0.8))
        ax.text(x0, y0 - 4, name, color="tab:red", fontsize=8)
    ax.set_title("home-pose view (linear intensity) and socket count regions")
    ax.axis("off")
    fig.savefig(out / "board.png", bbox_inches="tight")
    plt.close(fig)
    strips = (("events_full.png", full, "events per pixel, 640x480", "events per pixel (4 = 4 or more)"),
              ("events_80.png", small, "input spikes, 80x80", "spike (1) or none (0)"))
    for name, frames, title, unit in strips:
        n = len(frames)
        fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 2.8), dpi=120, squeeze=False)
        for i, (a, f) in enumerate(zip(axes[0], frames)):
            im = a.imshow(np.minimum(f, 4) if f.dtype != bool else f, cmap="gray_r", interpolation="nearest",
                          vmin=0, vmax=4 if f.dtype != bool else 1)
            a.set_title(f"bin {i} ({int(f.sum())} in all)", fontsize=8)
            a.axis("off")
        fig.colorbar(im, ax=axes[0].tolist(), label=unit, shrink=0.8)
        fig.suptitle(f"{title}, one 20 ms bin each (the first {n})", fontsize=9)
        fig.savefig(out / name, bbox_inches="tight")
        plt.close(fig)


def _sense(rig, seed: int, bins: int, bar):
    """Yield (int32[n, H, W] events per pixel, bool[n, 80, 80] spikes) pieces of `bins` home-pose bins.

    The stream and seed are those of `neurojax run` (`home_pose.home_stream`), so a seed senses the same events.
    """
    import jax
    import numpy as np

    from neurojax.experiments import home_pose as home

    start, advance = home.home_stream(rig, counts=True)
    carry, n = start(jax.random.PRNGKey(seed)), home.chunk_steps(bins)
    for b0 in range(0, bins, n):
        carry, (counts, spikes) = advance(carry, n)
        keep = min(n, bins - b0)
        bar.update(keep)
        yield np.asarray(counts[:keep]), np.asarray(spikes[:keep])


def main(args: argparse.Namespace) -> int:
    import jax
    import numpy as np

    from robot import camera, socketboard

    from neurojax.bridges import event_files
    from neurojax.cli.paths import check_dir
    from neurojax.experiments.progress import Progress

    if args.bins < 1:
        raise ValueError(f"--bins must be at least 1, got {args.bins}")
    events_name = EVENT_FILES[args.events_format]
    check_dir(args.out, OUTPUTS + ((events_name,) if events_name else ()), args.overwrite)
    if events_name:
        try:
            event_files.load_faery()
        except ImportError as err:
            raise ValueError(f"--events-format {args.events_format}: {err}; or pass --events-format none") from None
    cfg = camera.load_rig(args.config, args.set)
    board = socketboard.make_board(cfg.scene)
    cam = camera.make_camera(cfg.camera)
    home = camera.home_pose(cfg)
    total = np.zeros((cam.height, cam.width), np.int64)
    full, small, spikes_per_bin = [], [], []

    def tally(pieces):
        """Keep the first STRIP_BINS bins for the strips and the sum of all; pass the counts on."""
        nonlocal total
        for counts, spikes in pieces:
            total = total + counts.sum(axis=0)
            full.extend(counts[:STRIP_BINS - len(full)])
            small.extend(spikes[:STRIP_BINS - len(small)])
            spikes_per_bin.extend(int(n) for n in spikes.sum(axis=(1, 2)))
            yield counts

    args.out.mkdir(parents=True, exist_ok=True)
    with Progress(args.bins, "bins", "camera") as bar:
        pieces = tally(_sense(cfg, args.seed, args.bins, bar))
        if events_name:
            n_events = event_files.write_events(args.out / events_name, pieces, cfg.dvs.bin_ms, (cam.width, cam.height))
        else:
            n_events = sum(int(c.sum()) for c in pieces)
    boxes = camera.socket_boxes(cfg, cam, home)
    per_socket = {}
    for name, (x0, y0, x1, y1) in zip(socketboard.SOCKETS, boxes):
        r0, r1 = max(int(np.floor(y0)), 0), min(int(np.ceil(y1)), cam.height)
        c0, c1 = max(int(np.floor(x0)), 0), min(int(np.ceil(x1)), cam.width)
        per_socket[name] = int(total[r0:r1, c0:c1].sum())
    ratio = per_socket["usb"] / max(per_socket["ethernet"], 1)
    render = jax.jit(camera.render)
    _save_pngs(args.out, np.exp(np.asarray(render(board, cam, home))), full, small, boxes, socketboard.SOCKETS)
    summary = {
        "bins": args.bins, "seed": args.seed, "n_sub": cfg.dvs.n_sub, "bin_ms": cfg.dvs.bin_ms,
        "events_total": int(total.sum()), "events_per_socket": per_socket, "usb_over_ethernet": ratio,
        "spikes80_per_bin": spikes_per_bin,
        "socket_boxes_px": {n: [round(float(v), 1) for v in b] for n, b in zip(socketboard.SOCKETS, boxes)},
        "config": str(args.config or "configs/scene.toml"), "overrides": list(args.set),
        "events_file": events_name,
    }
    (args.out / "camera_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    for name, n in per_socket.items():
        print(f"{name:12s} {n:9d} events in {args.bins} bins")
    print(f"usb/ethernet event ratio: {ratio:.2f}")
    written = OUTPUTS + ((events_name,) if events_name else ())
    print(f"outputs in {args.out}: {', '.join(written)}" + (f" ({n_events} events)" if events_name else ""))
    return 0
