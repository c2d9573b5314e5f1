"""Home-pose runs: the socketboard seen by the vibrating eye-in-hand DVS, fed through the pipeline.

`HomeEnv` is the world with the arm held at its home pose: `reset(env, key) -> HomeState` and
`step(env, state) -> (state, spikes)` are pure, like the closed-loop `Env`
(neurojax/experiments/env.py), but open loop: the actor drives nothing, so a seed's events are the
same for every network. A home run senses with the env (or reads a recording) and runs the
pipeline on the spikes; scans and `neurojax reproduce` sense once and run many networks on them.
"""
from __future__ import annotations

import dataclasses
import json
from functools import partial
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.bridges import event_files
from neurojax.engine import config as nconfig
from neurojax.engine import pytree
from neurojax.engine.network import run
from neurojax.paper.actor import DIRECTIONS
from neurojax.paper.timeline import events as timeline_events, first_spike_table
from neurojax.paper.wiring import Pipeline
from robot import camera, dvs, event_camera, socketboard

FIELDS = ("input", "selective", "memory", "gated")


RIGS = {"full": "scene.toml", "cpu": "rig_cpu.toml"}  # the camera/DVS rigs shipped in configs/


def load_rig(name_or_path: str, overrides=()) -> camera.RigConfig:
    """The camera/DVS config: a path, or a file name inside configs/."""
    path = Path(name_or_path)
    if not path.is_file():
        path = nconfig.config_dir() / name_or_path
    return camera.load_rig(path, overrides)


def run_keys(key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """A home-pose run's keys from its seed key: tremor phases, sensor state, the bins (noise, rate code)."""
    k_tremor, k_init, k_bins = jax.random.split(key, 3)
    return k_tremor, k_init, k_bins


@pytree.dataclass(data=("board", "cam", "dvs_params", "home"))
@dataclasses.dataclass(frozen=True, eq=False)
class HomeEnv:
    """The arm held at its home pose, its camera vibrating (a pytree: arrays are leaves, configs static)."""
    rig: camera.RigConfig
    board: socketboard.Board
    cam: camera.Camera
    dvs_params: dvs.DVSParams
    home: camera.Pose
    kernel: str                  # DVS bin implementation, resolved from camera.kernel


class HomeState(NamedTuple):
    """One home-pose run's sensor state."""
    sensor: dvs.DVSState
    tremor: camera.Tremor
    k_bins: jax.Array    # PRNG key of the bins' noise and rate code
    t: jax.Array         # f32 bins sensed so far


def make_home_env(rig: camera.RigConfig) -> HomeEnv:
    """Build a `HomeEnv` (host side)."""
    cam = camera.make_camera(rig.camera)
    return HomeEnv(rig, socketboard.make_board(rig.scene), cam, dvs.make_params(rig.dvs, cam.height, cam.width),
                   camera.home_pose(rig), event_camera.resolve_kernel(rig.camera.kernel))


def reset(env: HomeEnv, key: jax.Array) -> HomeState:
    """A run from its seed key: the camera's tremor phases and the sensor looking at the first pose."""
    k_tremor, k_init, k_bins = run_keys(key)
    tremor = camera.make_tremor(env.rig.tremor, k_tremor)
    pose0 = jax.tree.map(lambda a: a[0], camera.tremor_poses(env.home, tremor, jnp.zeros(1)))
    return HomeState(dvs.init(k_init, env.dvs_params, camera.render(env.board, env.cam, pose0)), tremor, k_bins,
                     jnp.float32(0.0))


def step_counts(env: HomeEnv, state: HomeState) -> tuple[HomeState, tuple[jax.Array, jax.Array]]:
    """Sense one 20 ms bin (pure): the new state, the sensor's events per pixel int32[H, W] and the
    input spikes bool[80, 80]. Nothing of them feeds the next step (open loop)."""
    bin_s, b = env.rig.dvs.bin_ms * 1e-3, state.t
    poses = camera.tremor_poses(env.home, state.tremor, camera.bin_times(b * bin_s, env.rig.dvs.n_sub, bin_s))
    sensor, counts, spikes = event_camera.frame_bin(env.board, env.cam, env.dvs_params, state.sensor,
                                                    jax.random.fold_in(state.k_bins, b), poses, kernel=env.kernel,
                                                    unroll=env.rig.dvs.unroll)
    return state._replace(sensor=sensor, t=b + 1), (counts, spikes)


def step(env: HomeEnv, state: HomeState) -> tuple[HomeState, jax.Array]:
    """`step_counts` without the per-pixel events: the new state and the input spikes bool[80, 80]."""
    state, (_, spikes) = step_counts(env, state)
    return state, spikes


def rollout(env: HomeEnv, state: HomeState, steps: int) -> tuple[HomeState, jax.Array]:
    """`steps` steps from `state`: the final state and the spikes bool[steps, 80, 80]."""
    return jax.lax.scan(lambda s, _: step(env, s), state, None, length=steps)


def rollout_counts(env: HomeEnv, state: HomeState, steps: int):
    """`rollout` also giving the events per pixel: (state, (int32[steps, H, W], bool[steps, 80, 80]))."""
    return jax.lax.scan(lambda s, _: step_counts(env, s), state, None, length=steps)


def home_stream(rig: camera.RigConfig, counts: bool = False) -> tuple[Callable, Callable]:
    """Compiled (start(key) -> carry, advance(carry, n) -> (carry, spikes bool[n, 80, 80])) of a home run.

    The env is bound, not passed: its arrays compile in as constants, as in `make_home_events`, so
    pieces joined equal the scans' events bit for bit (XLA folds constants, which can round
    differently). With `counts`, advance gives (events per pixel, spikes), as `rollout_counts`.
    """
    env = make_home_env(rig)
    return jax.jit(partial(reset, env)), jax.jit(partial(rollout_counts if counts else rollout, env), static_argnums=1)


def recorded_event_stream(rig: camera.RigConfig, binned: event_files.Binned) -> tuple[Callable, Callable]:
    """(start, advance) as `home_stream`, giving a recording's spikes: the seed key seeds only the rate code.

    Host functions (the file is binned on the host, each piece encoded by one compiled call). With the
    events `neurojax camera` writes for a seed, the same seed gives the simulated stream's spikes.
    """
    start_file, advance_file = event_files.file_stream(binned, rig.dvs)

    def start(key: jax.Array):
        return start_file(run_keys(key)[2]), 0

    def advance(carry, n: int):
        k, b0 = carry
        k, spikes = advance_file(k, jnp.arange(b0, b0 + n, dtype=jnp.float32))
        return (k, b0 + n), spikes

    return start, advance


def make_home_events(rig: camera.RigConfig):
    """A pure function (key, steps) -> bool[steps, 80, 80] of input spikes at the home pose."""
    env = make_home_env(rig)

    def events(key: jax.Array, steps: int) -> jax.Array:
        return rollout(env, reset(env, key), steps)[1]

    return events


def socket_boxes(rig: camera.RigConfig, shape) -> np.ndarray:
    """f64[4, 4]: each socket's box (x0, y0, x1, y1) at the home pose in pixels of a field of `shape`."""
    cam = camera.make_camera(rig.camera)
    boxes = np.asarray(camera.socket_boxes(rig, cam, camera.home_pose(rig)), np.float64)
    return boxes * np.array([shape[1] / cam.width, shape[0] / cam.height] * 2)


def socket_labels(rig: camera.RigConfig, shape) -> np.ndarray:
    """int[H, W]: index (SOCKETS order) of the socket nearest to each field pixel at the home pose."""
    boxes = socket_boxes(rig, shape)
    cx = (boxes[:, 0] + boxes[:, 2]) / 2
    cy = (boxes[:, 1] + boxes[:, 3]) / 2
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


def chunk_steps(steps: int, updates: int = 20, least: int = 10) -> int:
    """Steps per compiled call of a chunked run: about `updates` calls, never fewer than `least` steps each."""
    return max(least, -(-steps // updates))


def sense_and_run(pipe: Pipeline, rig: camera.RigConfig, key: jax.Array, steps: int, target: str,
                  on_step: Callable[[int], None] | None = None,
                  recording: event_files.Binned | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Sense `steps` bins at the home pose and run `pipe` on them, a chunk of steps per compiled call.

    Returns (events bool[steps, 80, 80], probes as `run_home`): the same arrays as
    `make_home_events` then `run_home` (each step depends only on the steps before it; the last
    chunk runs past `steps` and is cut). `on_step(done)` is called after each chunk. With a
    `recording` (`event_files.load_binned`) its events are the input instead of the simulated camera.
    """
    n = chunk_steps(steps)
    start, sense = home_stream(rig) if recording is None else recorded_event_stream(rig, recording)
    think = _run(pipe)
    inputs = {"user": jnp.broadcast_to(jnp.asarray(pipe.user_input(target)), (n, len(pipe.classes))),
              "contact": jnp.zeros((n, 1), bool)}
    carry, state = start(key), pipe.net.state
    events, outs = [], []
    for b0 in range(0, steps, n):
        carry, ev = sense(carry, n)
        state, out = think(pipe.net.params, state, {**inputs, "events": ev})
        events.append(np.asarray(ev))
        outs.append({k: np.asarray(v) for k, v in out.items()})
        if on_step is not None:
            on_step(min(b0 + n, steps))
    return np.concatenate(events)[:steps], {k: np.concatenate([o[k] for o in outs])[:steps] for k in outs[0]}


def _window(s: np.ndarray, n: int = 5) -> np.ndarray:
    """Spikes summed over the last n steps (fields whose v is reset every step show spikes instead)."""
    c = np.cumsum(s.astype(np.int32), axis=0)
    return c - np.concatenate([np.zeros((n,) + c.shape[1:], c.dtype), c[:-n]])


def moments(tl: dict) -> list[tuple[str, int]]:
    """Every event of a timeline as (label, step) in time order: the raster marks them all."""
    return [(e.label, e.step) for e in timeline_events(tl)]


SNAPSHOT_EVENTS = ("first DNF spike", "peak on", "CoD", "CoS", "EB2 on")


def snapshots(tl: dict, most: int = 7) -> list[tuple[str, int]]:
    """The events worth a field snapshot: first spike, each peak, each CoD, CoS and EB2's onset, and
    the first classification; past `most`, the first `most - 2` and the last two (CoS, EB2 on)."""
    first_cls = tl["first_classification"]["step"] if tl["first_classification"] else None
    keep = [(label, step) for label, step in moments(tl)
            if label.startswith(SNAPSHOT_EVENTS) or (label.startswith("classified") and step == first_cls)]
    return keep if len(keep) <= most else keep[:most - 2] + keep[-2:]


def describe(tl: dict, target: str) -> str:
    """The timeline printed by `neurojax run`: events in time order, the outcome, then first spikes."""
    lines = [f"target: {target}", "timeline (step, event):"]
    lines += [f"  {e.step:>5}  {e.label}{' ' + e.detail if e.detail else ''}" for e in timeline_events(tl)] \
        or ["  (no events)"]
    moving = [d for d, on in zip(DIRECTIONS, tl["actor_output"]) if on]
    lines.append(f"final selection: {tl['final_selection'] or 'none'}; actor output {', '.join(moving) or 'none'} "
                 f"([{','.join(DIRECTIONS)}] = {tl['actor_output']})")
    lines += ["first spike of each population (step):", first_spike_table(tl["first_spike"])]
    return "\n".join(lines)


OUTPUTS = ("summary.json", "raster.png", "traces.npz")


def report_text(tl: dict, target: str, out: Path) -> str:
    """What `neurojax run` prints: the timeline (`describe`), ending with where the outputs are."""
    return describe(tl, target) + f"\noutputs in {out}: {', '.join(OUTPUTS)}"


def load_recording(cfg, path: str | Path, options: event_files.EventFileOptions = event_files.EventFileOptions()
                   ) -> event_files.Binned:
    """An event file binned into the steps of `cfg`'s rig, checked to last `cfg.run.steps` (host side, no tracing)."""
    return event_files.load_binned(path, options, load_rig(cfg.run.scene).dvs.bin_ms, cfg.run.steps)


def run_and_report(cfg, out: Path, on_step: Callable[[int], None] | None = None,
                   recording: event_files.Binned | None = None) -> dict:
    """Run the home-pose pipeline of config `cfg`, write OUTPUTS into `out`.

    `on_step(done)` reports the steps simulated so far (a progress line). A `recording`
    (`load_recording`) replaces the simulated camera; the seed then seeds only its rate code.
    """
    from neurojax.paper.wiring import build_pipeline
    from neurojax.experiments.figures import raster
    from neurojax.paper.timeline import timeline

    rig = load_rig(cfg.run.scene)
    pipe = build_pipeline(cfg)
    pipe = dataclasses.replace(pipe, net=pipe.net.probe(probes_for(pipe.net.spec.populations)))
    key = jax.random.PRNGKey(cfg.run.seed)
    events, out_ = sense_and_run(pipe, rig, key, cfg.run.steps, cfg.run.target, on_step, recording)
    spikes = {k[:-2]: v for k, v in out_.items() if k.endswith(".s")}
    volts = {k[:-2]: v for k, v in out_.items() if k.endswith(".v")}
    labels = socket_labels(rig, cfg.input.shape)
    tl = timeline(spikes, pipe.classes, labels, pipe.classifier_out, cfg.run.peak_min)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"target": cfg.run.target, "seed": cfg.run.seed, "steps": cfg.run.steps,
               "numerics": cfg.run.numerics,
               **({} if recording is None else {"events_file": str(recording.path),
                                                "events_options": dataclasses.asdict(recording.options)}),
               **{k: v for k, v in tl.items() if k != "first_spike"},
               "first_spike": tl["first_spike"],
               "events_per_socket": {c: int(np.asarray(events)[:, labels == i].sum())
                                     for i, c in enumerate(pipe.classes)}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    np.savez_compressed(out / "traces.npz", **{f"spikes/{k}": v for k, v in spikes.items()},
                        **{f"v/{k}": v for k, v in volts.items()}, **{"spikes/events": np.asarray(events)})
    images = {"input": _window(spikes["input"]), "selective": volts["selective"],
              "memory": volts["memory"], "gated": _window(spikes["gated"])}
    units = "Loihi integer units" if cfg.run.numerics == "fixed" else "float model"
    raster(spikes, images, moments(tl), out / "raster.png",
           title=f"neurojax pipeline, target {cfg.run.target}, {cfg.run.numerics} numerics, seed {cfg.run.seed}",
           snapshots=snapshots(tl), sockets=dict(zip(pipe.classes, socket_boxes(rig, cfg.input.shape))),
           image_units={"input": "spikes in the last 5 steps", "selective": f"voltage v ({units})",
                        "memory": f"voltage v ({units})", "gated": "spikes in the last 5 steps"})
    return {"summary": summary, "timeline": tl, "text": report_text(tl, cfg.run.target, out)}
