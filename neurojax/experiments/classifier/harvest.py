"""In-loop classifier data: what the classifier really receives in closed-loop trials, labelled.

Each step of a closed-loop trial (`neurojax.experiments.closed_loop`) gives the gated 40x40 field
(the relational network's output, the classifier's input) and the selective DNF's spikes. The step
is labelled with the socket under the peak: the peak's centroid (at least `peak_min` selective
spikes) is compared with the four socket centres projected into the image at that step's camera
pose (the tip's position plus the mount offset; the controller holds the home orientation), and
the nearest socket within `max_px` field pixels is the label (else -1). A harvest folder holds one
compressed part per trial (`parts/trial_NNNNNN.npz`, the steps with a label) and
the records of the sweep store (`records.csv`, `meta.json`), so a harvest resumes like `trials`.
Home-pose harvests (`home_chunk_runner`) hold the same views of the arm at rest: one part per seed
with the runs of each target asked for, labelled by the home-pose runs' own rule (the socket region
holding most selective spikes).

Part arrays (docs/classifier.md, "In-loop data"): gated uint8[n, 200] (np.packbits of the 40x40
field), label int8[n] (index into SOCKETS), step int32[n] (1-based control step), tip float32[n, 3]
(m, world; closed-loop parts), and the trial's seed, target (home-pose parts: int8[n], the target
of each view's run) and peak_min.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import NamedTuple, Sequence

import jax
import numpy as np

from robot import arm as rarm
from robot import camera, socketboard

GATED = "gated"
FIELD = 40 * 40


class Views(NamedTuple):
    """Harvested steps of many trials, in trial then step order."""
    gated: np.ndarray   # bool[n, 40, 40]
    label: np.ndarray   # int8[n]
    step: np.ndarray    # int32[n], 1-based
    trial: np.ndarray   # int32[n], index of the trial's part in the harvest
    seed: np.ndarray    # int64[n], the trial's seed
    target: np.ndarray  # int8[n], the trial's target (SOCKETS index)


def peak_labels(env, selective: np.ndarray, tip: np.ndarray, peak_min: int, max_px: float = 8.0) -> np.ndarray:
    """int8[T]: the socket under the selective peak at each step (-1: no peak, or none near it).

    selective bool[T, H, W] field spikes; tip f[T, 3] the plug tip after each step (the camera pose
    the next step's events come from).
    """
    T, H, W = selective.shape
    home = rarm.forward_kinematics(env.arm, env.arm.home_q)
    offset, rot = np.asarray(home.cam_pos) - np.asarray(home.tip_pos), np.asarray(home.cam_mat, np.float32)
    centres = socketboard.socket_centres(env.rig.scene)
    pts = np.concatenate([centres, np.zeros((len(centres), 1))], axis=1).astype(np.float32)
    cam = env.rig.camera
    scale = np.array([W / cam.width, H / cam.height])
    sel = selective.reshape(T, -1).astype(np.float64)
    n = sel.sum(1)
    r, c = (np.mgrid[0:H, 0:W] + 0.5).reshape(2, -1)
    prev = np.vstack([home.tip_pos[None], tip[:-1]]) if T else tip
    ok = (n >= peak_min) & np.isfinite(prev).all(axis=1)
    out = np.full(T, -1, np.int8)
    if not ok.any():
        return out
    idx = np.flatnonzero(ok)
    cy, cx = (sel[idx] @ r) / n[idx], (sel[idx] @ c) / n[idx]
    pos = np.asarray(prev[idx] + offset, np.float32)
    uv = np.asarray(jax.vmap(lambda p: camera.project(env.cam, camera.Pose(p, rot), pts))(pos)) * scale  # field px
    d = np.hypot(uv[..., 0] - cx[:, None], uv[..., 1] - cy[:, None])
    k = np.argmin(d, axis=1)
    near = d[np.arange(len(idx)), k] <= max_px
    out[idx[near]] = k[near]
    return out


def trial_views(env, log, i: int, peak_min: int, max_px: float = 8.0) -> dict[str, np.ndarray]:
    """The labelled steps of trial i of a StepLog (arrays of a part; a step's gated field may be empty)."""
    from neurojax.experiments.closed_loop import unpack
    n = int(log.active[i].sum())
    spikes = unpack(env, log.packed[i, :n])
    gated = spikes[GATED].reshape(n, -1)
    label = peak_labels(env, spikes["selective"], log.tip[i, :n], peak_min, max_px)
    keep = np.flatnonzero(label >= 0)
    return {"gated": np.packbits(gated[keep], axis=-1), "label": label[keep], "step": (keep + 1).astype(np.int32),
            "tip": log.tip[i, keep].astype(np.float32)}


def chunk_runner(env, out: Path, peak_min: int | None = None, max_px: float = 8.0):
    """run_chunk for `sweeps.store.run_sweep`: runs a batch of trial items, writes one part per trial,
    returns one record per trial (its part, steps run, labelled views per socket)."""
    from neurojax.experiments import closed_loop as trial
    if GATED not in env.pops:
        raise ValueError(f"the pipeline has no population {GATED!r} to harvest")
    pm = env.pipe.cfg.run.peak_min if peak_min is None else peak_min
    (out / "parts").mkdir(parents=True, exist_ok=True)

    def run_chunk(items):
        log = trial.run_batch(env, [it["seed"] for it in items], [it["target"] for it in items])
        recs = []
        for i, it in enumerate(items):
            v = trial_views(env, log, i, pm, max_px)
            name = f"parts/trial_{it['trial']:06d}.npz"
            np.savez_compressed(out / name, seed=it["seed"], target=socketboard.SOCKETS.index(it["target"]),
                                peak_min=pm, **v)
            counts = np.bincount(v["label"].astype(np.int64), minlength=len(socketboard.SOCKETS))
            recs.append({"part": name, "steps": int(log.active[i].sum()), "views": int(len(v["label"])),
                         **{f"views_{s}": int(c) for s, c in zip(socketboard.SOCKETS, counts)}})
        return recs
    return run_chunk


def home_chunk_runner(cfg, rig: camera.RigConfig, out: Path, steps: int, targets: Sequence[str],
                      numerics: str | None = None):
    """run_chunk for `sweeps.store.run_sweep` over home-pose seeds: each item's events (seed `item["seed"]`)
    run the pipeline of config `cfg` once per target; one part per item holds the labelled views of all.

    The label is the home-pose runs' own rule (`timeline.peak_sockets`): the socket region holding most
    selective spikes, at steps with at least `run.peak_min` of them.
    """
    from neurojax.experiments.home_pose import make_home_events, socket_labels
    from neurojax.paper.timeline import peak_sockets, socket_counts
    from neurojax.paper.wiring import build_pipeline
    pipe = build_pipeline(cfg, numerics, probes=("selective.s", f"{GATED}.s"))
    if GATED not in pipe.net.spec.populations:
        raise ValueError(f"the pipeline has no population {GATED!r} to harvest")
    net, pm = pipe.net, cfg.run.peak_min
    regions = socket_labels(rig, cfg.input.shape)
    events_of = make_home_events(rig)
    users = jax.numpy.asarray(np.stack([pipe.user_input(t) for t in targets]))
    no_contact = jax.numpy.zeros((1,), bool)

    def one(events, user):
        def body(s, ev):
            return net.step(net.params, s, {"events": ev, "user": user, "contact": no_contact})
        return jax.lax.scan(body, net.state, events)[1]

    go = jax.jit(jax.vmap(lambda key: jax.vmap(lambda u: one(events_of(key, steps), u))(users)))
    (out / "parts").mkdir(parents=True, exist_ok=True)

    def run_chunk(items):
        res = go(jax.vmap(jax.random.PRNGKey)(jax.numpy.asarray([it["seed"] for it in items])))
        sel, gated = np.asarray(res["selective.s"]), np.asarray(res[f"{GATED}.s"])
        recs = []
        for i, it in enumerate(items):
            parts = {"gated": [], "label": [], "step": [], "target": []}
            for j, t in enumerate(targets):
                label = peak_sockets(socket_counts(sel[i, j], regions, len(socketboard.SOCKETS)), pm).astype(np.int8)
                keep = np.flatnonzero(label >= 0)
                parts["gated"].append(np.packbits(gated[i, j].reshape(steps, -1)[keep], axis=-1))
                parts["label"].append(label[keep])
                parts["step"].append((keep + 1).astype(np.int32))
                parts["target"].append(np.full(len(keep), socketboard.SOCKETS.index(t), np.int8))
            v = {k: np.concatenate(a) for k, a in parts.items()}
            name = f"parts/trial_{it['trial']:06d}.npz"
            np.savez_compressed(out / name, seed=it["seed"], peak_min=pm, **v)
            counts = np.bincount(v["label"].astype(np.int64), minlength=len(socketboard.SOCKETS))
            recs.append({"part": name, "steps": steps * len(targets), "views": int(len(v["label"])),
                         **{f"views_{s}": int(c) for s, c in zip(socketboard.SOCKETS, counts)}})
        return recs
    return run_chunk


def load(folders: Sequence[str | Path], seeds: Sequence[int] | None = None) -> Views:
    """The views of harvest folders (their records.csv and parts), optionally only trials of `seeds`."""
    parts = []
    for folder in map(Path, folders):
        rec_path = folder / "records.csv"
        if not rec_path.is_file():
            raise ValueError(f"{folder}: not a harvest folder (no records.csv); make one with `neurojax harvest`")
        with open(rec_path, newline="") as f:
            for row in csv.DictReader(f):
                if seeds is None or int(row["seed"]) in seeds:
                    parts.append(folder / row["part"])
    gated, label, step, trial, seed, target = [], [], [], [], [], []
    for k, p in enumerate(parts):
        if not p.is_file():
            raise ValueError(f"{p}: harvest part missing (rerun `neurojax harvest --resume`)")
        z = np.load(p)
        n = len(z["label"])
        gated.append(np.unpackbits(z["gated"], axis=-1, count=FIELD).astype(bool).reshape(n, 40, 40))
        label.append(z["label"])
        step.append(z["step"])
        trial.append(np.full(n, k, np.int32))
        seed.append(np.full(n, int(z["seed"]), np.int64))
        target.append(np.broadcast_to(np.asarray(z["target"], np.int8), (n,)))
    if not parts:
        return Views(np.zeros((0, 40, 40), bool), *(np.zeros(0, d) for d in (np.int8, np.int32, np.int32, np.int64, np.int8)))
    return Views(*(np.concatenate(a) for a in (gated, label, step, trial, seed, target)))


def windows(v: Views, bins: int, min_spikes: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Classifier samples from harvested views: non-overlapping runs of `bins` consecutive steps of one
    trial with one label and at least `min_spikes` gated spikes in all.

    Returns x bool[n, bins, 40, 40], y int32[n] and the seed int64[n] of each sample's trial.
    """
    xs, ys, ss = [], [], []
    brk = np.flatnonzero((np.diff(v.trial) != 0) | (np.diff(v.step) != 1) | (np.diff(v.label) != 0)) + 1
    for lo, hi in zip(np.r_[0, brk], np.r_[brk, len(v.label)]):
        for a in range(lo, hi - bins + 1, bins):
            x = v.gated[a:a + bins]
            if x.sum() >= min_spikes:
                xs.append(x)
                ys.append(int(v.label[a]))
                ss.append(int(v.seed[a]))
    if not xs:
        return np.zeros((0, bins, 40, 40), bool), np.zeros(0, np.int32), np.zeros(0, np.int64)
    return np.stack(xs), np.asarray(ys, np.int32), np.asarray(ss, np.int64)


def folder_windows(folders: Sequence[str | Path], bins: int, fraction: float):
    """`windows` of each harvest folder, with each folder's own `split_by_seed` (so a validation split
    holds out the last trials of every harvest, closed-loop and home-pose alike).

    Returns x, y, seeds as `windows` and the validation mask bool[n].
    """
    xs, ys, ss, vs = [], [], [], []
    for folder in folders:
        x, y, s = windows(load([folder]), bins)
        xs.append(x), ys.append(y), ss.append(s), vs.append(split_by_seed(s, fraction))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ss), np.concatenate(vs)


def split_by_seed(seeds: np.ndarray, fraction: float) -> np.ndarray:
    """bool mask of the samples whose trial seed is among the last `fraction` of the distinct seeds
    (a validation split that never shares a trial with training)."""
    uniq = np.unique(seeds)
    k = int(round(len(uniq) * fraction))
    return np.isin(seeds, uniq[len(uniq) - k:]) if k else np.zeros(len(seeds), bool)


def summary(v: Views) -> dict:
    """Views per socket and trials of a harvest (printed by the command, stored in its summary)."""
    counts = np.bincount(v.label.astype(np.int64), minlength=len(socketboard.SOCKETS)) if len(v.label) else \
        np.zeros(len(socketboard.SOCKETS), int)
    return {"views": int(len(v.label)), "trials": int(len(np.unique(v.trial))),
            "views_per_socket": {s: int(c) for s, c in zip(socketboard.SOCKETS, counts)}}


def write_summary(out: Path, v: Views, extra: dict) -> Path:
    path = Path(out) / "summary.json"
    path.write_text(json.dumps({**summary(v), **extra}, indent=2) + "\n")
    return path
