"""Home-pose runs: the socketboard seen by the vibrating eye-in-hand DVS, fed through the pipeline."""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import config as nconfig
from robot import dvs
from neurojax.engine.network import run
from neurojax.paper.wiring import Pipeline
from robot import camera, socketboard

FIELDS = ("input", "selective", "memory", "gated")


def load_rig(name_or_path: str, overrides=()) -> camera.RigConfig:
    """The camera/DVS config: a path, or a file name inside configs/."""
    path = Path(name_or_path)
    if not path.is_file():
        path = nconfig.config_dir() / name_or_path
    return camera.load_rig(path, overrides)


def make_home_events(rig: camera.RigConfig):
    """A pure function (key, steps) -> bool[steps, 80, 80] of input spikes at the home pose."""
    board = socketboard.make_board(rig.scene)
    cam = camera.make_camera(rig.camera)
    params = dvs.make_params(rig.dvs, cam.height, cam.width)
    home = camera.home_pose(rig)
    bin_s, n_sub = rig.dvs.bin_ms * 1e-3, rig.dvs.n_sub

    def events(key: jax.Array, steps: int) -> jax.Array:
        k_tremor, k_init, k_bins = jax.random.split(key, 3)
        tremor = camera.make_tremor(rig.tremor, k_tremor)
        start = jax.tree.map(lambda a: a[0], camera.tremor_poses(home, tremor, jnp.zeros(1)))
        state = dvs.init(k_init, params, camera.render(board, cam, start))

        def body(s, b):
            poses = camera.tremor_poses(home, tremor, camera.bin_times(b * bin_s, n_sub, bin_s))
            s, _, spikes = camera.frame_bin(board, cam, params, s, jax.random.fold_in(k_bins, b), poses)
            return s, spikes

        return jax.lax.scan(body, state, jnp.arange(steps, dtype=jnp.float32))[1]

    return events


def socket_labels(rig: camera.RigConfig, shape) -> np.ndarray:
    """int[H, W]: index (SOCKETS order) of the socket nearest to each field pixel at the home pose."""
    cam = camera.make_camera(rig.camera)
    boxes = camera.socket_boxes(rig, cam, camera.home_pose(rig))
    cx = (boxes[:, 0] + boxes[:, 2]) / 2 * shape[1] / cam.width
    cy = (boxes[:, 1] + boxes[:, 3]) / 2 * shape[0] / cam.height
    r, c = np.mgrid[0:shape[0], 0:shape[1]] + 0.5
    return np.argmin((r[..., None] - cy) ** 2 + (c[..., None] - cx) ** 2, axis=-1)


def probes_for(pipe_spec_pops) -> tuple[str, ...]:
    return tuple(f"{k}.s" for k in pipe_spec_pops) + tuple(f"{f}.v" for f in FIELDS)


def run_home(pipe: Pipeline, events: jax.Array, target: str) -> dict[str, np.ndarray]:
    """Run `pipe` (built with `probes_for`) on events bool[T, 80, 80] with the user asking for `target`."""
    T = events.shape[0]
    inputs = {"events": events, "user": jnp.broadcast_to(jnp.asarray(pipe.user_input(target)), (T, len(pipe.classes))),
              "contact": jnp.zeros((T, 1), bool)}
    _, out = _run(pipe)(pipe.net.params, pipe.net.state, inputs)
    return {k: np.asarray(v) for k, v in out.items()}


def _run(pipe: Pipeline):
    return jax.jit(partial(run, pipe.net))


def _window(s: np.ndarray, n: int = 5) -> np.ndarray:
    """Spikes summed over the last n steps (fields whose v is reset every step show spikes instead)."""
    c = np.cumsum(s.astype(np.int32), axis=0)
    return c - np.concatenate([np.zeros((n,) + c.shape[1:], c.dtype), c[:-n]])


def moments(tl: dict) -> list[tuple[str, int]]:
    """The key steps of a timeline, for raster snapshots."""
    m = [("first DNF spike", tl["first_dnf_spike_step"]), ("peak formed", tl["peak_formed_step"])]
    if tl["first_classification"]:
        m.append(("classified", tl["first_classification"]["step"]))
    m += [("CoD", s) for s in tl["cod_steps"][:2]]
    m += [(f"peak on {v}", s) for v, s in list(zip(tl["visited"], tl["visit_steps"]))[1:3]]
    m += [("CoS", tl["cos_step"]), ("EB2 on", tl["eb2_onset_step"])]
    return sorted({(lbl, s) for lbl, s in m if s is not None}, key=lambda x: x[1])


def describe(tl: dict, target: str) -> str:
    """The human-readable timeline printed by `neurojax run`."""
    lines = [f"target: {target}"]
    for name, step in tl["first_spike"].items():
        lines.append(f"  step {step if step is not None else '-':>5}  first spike of {name}")
    lines.append(f"peak formed at step {tl['peak_formed_step']} on {tl['peak_location']}")
    for c in tl["classifications"][:20]:
        lines.append(f"  step {c['step']:>5}  classified as {c['class']}")
    if len(tl["classifications"]) > 20:
        lines.append(f"  ... {len(tl['classifications']) - 20} more classifications")
    lines.append(f"CoD spikes at steps {tl['cod_steps']}")
    lines.append(f"visited sockets: {' -> '.join(tl['visited']) or '-'} (steps {tl['visit_steps']})")
    lines.append(f"CoS at step {tl['cos_step']}; precondition released at {tl['precondition_release_step']}; "
                 f"EB2 onset at {tl['eb2_onset_step']}")
    lines.append(f"final selection: {tl['final_selection']}; actor output [-z,-y,+y,+x,-x] = {tl['actor_output']}")
    return "\n".join(lines)


def run_and_report(cfg, out: Path) -> dict:
    """Run the home-pose pipeline of config `cfg`, write summary.json, raster.png and traces.npz."""
    from neurojax.paper.wiring import build_pipeline
    from neurojax.experiments.figures import raster
    from neurojax.paper.timeline import timeline

    rig = load_rig(cfg.run.scene)
    pipe0 = build_pipeline(cfg)
    pipe = build_pipeline(cfg, probes=probes_for(pipe0.net.spec.populations))
    key = jax.random.PRNGKey(cfg.run.seed)
    events = jax.jit(make_home_events(rig), static_argnums=1)(key, cfg.run.steps)
    out_ = run_home(pipe, events, cfg.run.target)
    spikes = {k[:-2]: v for k, v in out_.items() if k.endswith(".s")}
    volts = {k[:-2]: v for k, v in out_.items() if k.endswith(".v")}
    labels = socket_labels(rig, cfg.input.shape)
    tl = timeline(spikes, pipe.classes, labels, pipe.classifier_out, cfg.run.peak_min)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"target": cfg.run.target, "seed": cfg.run.seed, "steps": cfg.run.steps,
               "numerics": cfg.run.numerics, **{k: v for k, v in tl.items() if k != "first_spike"},
               "first_spike": tl["first_spike"],
               "events_per_socket": {c: int(np.asarray(events)[:, labels == i].sum())
                                     for i, c in enumerate(pipe.classes)}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    np.savez_compressed(out / "traces.npz", **{f"spikes/{k}": v for k, v in spikes.items()},
                        **{f"v/{k}": v for k, v in volts.items()}, **{"spikes/events": np.asarray(events)})
    images = {"input": _window(spikes["input"]), "selective": volts["selective"],
              "memory": volts["memory"], "gated": _window(spikes["gated"])}
    raster(spikes, images, moments(tl), out / "raster.png",
           title=f"neurojax pipeline, target {cfg.run.target}, {cfg.run.numerics} numerics, seed {cfg.run.seed}")
    return {"summary": summary, "timeline": tl, "text": describe(tl, cfg.run.target) +
            f"\nwrote {out}/summary.json, raster.png, traces.npz"}
