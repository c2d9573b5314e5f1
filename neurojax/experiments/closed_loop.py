"""Closed-loop trials: arm camera -> DVS -> pipeline -> actor spikes -> arm, every 20 ms control step.

One control step k (paper "Simulated Robot", "Visual Servoing", EB2 in "Orchestrating Pipeline"):
  1. the camera poses of the previous step's physics substeps (`ArmObs.cam_pos/cam_mat`, the
     camera's motion during that 20 ms) are rendered and sensed as one DVS bin (`frame_bin`);
  2. the 80x80 input spikes, the user's one-hot target and the previous step's contact flag drive
     one pipeline step (`pipe.net.step`);
  3. the actor spikes ([-z, -y, +y, +x, -x]) drive one arm control step (`robot.arm.step`), whose
     observation (camera poses, contact, socket under the plug) feeds step k + 1.
Before step 1 the arm takes one settle step with zero actor output, so the first bin has real
camera motion (vibration). A trial ends at the first contact (EB2 CoS signal), when its physics
goes bad (NaN/unstable: a recorded failure) or at the time limit; a finished trial freezes.

Two backends, one interface (`run_trials(loop, items)` -> per-step arrays -> `records`):
- "native": C MuJoCo per trial in Python; the DVS + pipeline step for the whole batch is one jitted,
  vmapped device call per control step (`_think_batch`).
- "mjx": the trial is a jitted `lax.scan` over steps (done-masking freezes finished trials), vmapped
  over trials, run `SEGMENT` steps per device call until every trial has ended. For the GPU: on
  this CPU MJX is ~3000x slower than C MuJoCo.
Both record the same per-step arrays (packed spikes of every population, tip position, contact,
socket, bad), so the host-side record builder is shared.
"""
from __future__ import annotations

import dataclasses
import math
from functools import partial
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import sharding
from neurojax.engine.network import pack_spikes, unpack_spikes
from robot import dvs
from neurojax.paper import reference
from neurojax.paper.wiring import Pipeline
from robot import arm as rarm
from robot import camera, event_camera, socketboard

PAPER = reference.trials()  # the paper's simulated closed-loop figures (configs/paper_results.toml)


@dataclasses.dataclass(frozen=True, eq=False)
class Loop:
    """Everything a closed-loop trial needs (host-built; `make_loop`)."""
    arm: rarm.Arm
    pipe: Pipeline
    rig: camera.RigConfig
    board: socketboard.Board
    cam: camera.Camera
    dvs_params: dvs.DVSParams
    sub_idx: tuple[int, ...]     # physics substeps whose camera poses are the DVS sub-samples
    steps: int                   # time limit, pipeline control steps
    pops: tuple[str, ...]        # populations recorded, in packing order
    sizes: tuple[int, ...]       # their sizes
    labels: np.ndarray           # int[80, 80] socket (quadrant) of each field pixel at home
    home_cam: tuple[np.ndarray, np.ndarray]  # camera pose (pos, rot) at the nominal home
    kernel: str                  # DVS bin implementation, resolved from camera.kernel (robot/event_camera.py)


class StepLog(NamedTuple):
    """Per-step arrays of a batch of trials ([B, T, ...]; host numpy)."""
    packed: np.ndarray   # uint8[B, T, nbytes] spikes of every population (np.packbits of `Loop.pops`)
    tip: np.ndarray      # f64[B, T, 3] plug tip after the step's physics (m, world)
    contact: np.ndarray  # bool[B, T]
    socket: np.ndarray   # int32[B, T] socket under the plug at contact, else -1
    bad: np.ndarray      # bool[B, T]
    active: np.ndarray   # bool[B, T] the trial was still running at this step


def make_loop(arm: rarm.Arm, pipe: Pipeline, rig: camera.RigConfig, time_limit_s: float) -> Loop:
    """Build a `Loop` (host side). Raises ValueError on a bad time limit or sub-sample count."""
    n_phys, n_sub = arm.spec.n_substeps, rig.dvs.n_sub
    if tuple(pipe.classes) != socketboard.SOCKETS:
        raise ValueError(f"the network's classes {pipe.classes} are not the world's sockets {socketboard.SOCKETS}")
    if n_sub > n_phys:
        raise ValueError(f"dvs.n_sub = {n_sub} exceeds the arm's {n_phys} physics substeps per control step")
    if not time_limit_s > 0:
        raise ValueError(f"time limit must be > 0 s, got {time_limit_s}")
    if abs(rig.dvs.bin_ms * 1e-3 - arm.spec.control_dt) > 1e-9:
        raise ValueError(f"dvs.bin_ms = {rig.dvs.bin_ms} must equal the control step {arm.spec.control_dt * 1e3} ms")
    # sub-sample j sits at the end of equal parts of the bin: physics substep round((j+1) n_phys / n_sub) - 1
    sub_idx = tuple(int(round((j + 1) * n_phys / n_sub)) - 1 for j in range(n_sub))
    cam = camera.make_camera(rig.camera)
    pops = tuple(pipe.net.spec.populations)
    sizes = tuple(int(pipe.net.spec.populations[k].size) for k in pops)
    from neurojax.experiments.home_pose import socket_labels
    home = rarm.forward_kinematics(arm, arm.home_q)
    return Loop(arm, pipe, rig, socketboard.make_board(rig.scene), cam,
                dvs.make_params(rig.dvs, cam.height, cam.width), sub_idx,
                int(math.ceil(time_limit_s / arm.spec.control_dt - 1e-9)), pops, sizes,
                socket_labels(rig, tuple(pipe.cfg.input.shape)),
                (home.cam_pos, home.cam_mat),
                event_camera.resolve_kernel(rig.camera.kernel))


def servo_point(arm: rarm.Arm, rig: camera.RigConfig, shape=(80, 80)) -> tuple[float, float]:
    """(row, col) of the 80x80 field where the board point under the peg appears at home.

    The actor's -z disc belongs there (config `actor.z_centre`), not at the image centre: the camera
    sits `camera offset` beside the peg (docs/robot.md: pixel (320, 377) of 640x480 at home).
    """
    home = rarm.forward_kinematics(arm, arm.home_q)
    R = home.cam_mat  # columns: image right, image down, optical axis
    p = home.tip_pos.copy()
    p[2] = 0.0
    c = R.T @ (p - home.cam_pos)                          # camera frame, z = depth
    cam = rig.camera
    u, v = cam.width / 2 + cam.focal_px * c[0] / c[2], cam.height / 2 + cam.focal_px * c[1] / c[2]
    return (float(v / cam.height * shape[0]), float(u / cam.width * shape[1]))


# ------------------------------------------------------------------------------ device side
def _poses(loop: Loop, cam_pos, cam_mat, k_tremor, t) -> camera.Pose:
    """DVS sub-sample poses of control step t from its physics-substep camera poses.

    Adds the camera's own vibration on its flexible mount (`[tremor]` of the rig, the same 100 Hz
    model as the home-pose runs; `tremor.amplitude_mm = 0` turns it off): the arm's vibration forces
    move the camera only ~0.05 mm within a 20 ms bin, too slow to make edge events by themselves.
    NaN poses (a bad trial, frozen anyway) are replaced by the home pose so nothing turns NaN.
    """
    idx = np.array(loop.sub_idx)
    pos, rot = jnp.asarray(cam_pos, jnp.float32)[idx], jnp.asarray(cam_mat, jnp.float32)[idx]
    ok = jnp.isfinite(pos).all() & jnp.isfinite(rot).all()
    hp, hr = (jnp.asarray(a, jnp.float32) for a in loop.home_cam)
    pos, rot = jnp.where(ok, pos, hp), jnp.where(ok, rot, hr)
    tr = camera.make_tremor(loop.rig.tremor, k_tremor)
    times = t * loop.arm.spec.control_dt + jnp.asarray(idx, jnp.float32) * loop.arm.spec.timestep
    w = 2 * math.pi * tr.freq * times[:, None] + tr.phase
    off = tr.amp * jnp.concatenate([jnp.sin(w), jnp.zeros_like(times)[:, None]], axis=1)
    return camera.Pose(pos + jnp.einsum("nij,nj->ni", rot, off), rot)


def _init_sensor(loop: Loop, key, k_tremor, cam_pos, cam_mat) -> dvs.DVSState:
    """DVS state looking at the first pose of the settle step."""
    p = _poses(loop, cam_pos, cam_mat, k_tremor, jnp.float32(0.0))
    first = camera.Pose(p.pos[0], p.rot[0])
    return dvs.init(key, loop.dvs_params, camera.render(loop.board, loop.cam, first))


def _think(loop: Loop, net_state, dvs_state, key, k_tremor, t, cam_pos, cam_mat, user, contact, done):
    """One trial's sense + pipeline step (pure; vmap over trials). Finished trials (done) freeze.

    Returns: net state, DVS state, actor spikes int32[5], packed spikes uint8[nbytes] of `loop.pops`.
    """
    net = loop.pipe.net
    d2, _, events = event_camera.frame_bin(loop.board, loop.cam, loop.dvs_params, dvs_state, key,
                                           _poses(loop, cam_pos, cam_mat, k_tremor, t), kernel=loop.kernel,
                                           unroll=loop.rig.dvs.unroll)
    inputs = {"events": events, "user": user, "contact": jnp.reshape(contact, (1,))}
    n2, _ = net.step(net.params, net_state, inputs)
    keep = lambda old, new: jax.tree.map(lambda a, b: jnp.where(done, a, b), old, new)  # noqa: E731
    n2, d2 = keep(net_state, n2), keep(dvs_state, d2)
    actor = n2.spikes["actor"].reshape(-1).astype(jnp.int32) * ~done
    return n2, d2, actor, pack_spikes({k: n2.spikes[k] & ~done for k in loop.pops}, loop.pops)


def _keys(seed: int):
    """Per-trial keys: (reset, sensor init, sensor bins, vibration, camera tremor)."""
    return jax.random.split(jax.random.PRNGKey(seed), 5)


# ------------------------------------------------------------------------------ native backend
def _stack(trees):
    return jax.tree.map(lambda *a: jnp.stack(a), *trees)


def run_native(loop: Loop, seeds, targets, perturb: Callable | None = None) -> StepLog:
    """Run a batch of closed-loop trials with C MuJoCo physics (one trial at a time on the host).

    Args: seeds: int per trial (all randomness: reset noise, DVS, vibration); targets: socket names.
      perturb: optional `(trial, step, ArmState) -> ArmState` applied before each arm step (tests:
      inject NaN to check that a bad trial is recorded, not raised).
    Returns: the batch's `StepLog`.
    """
    arm, B, T = loop.arm, len(seeds), loop.steps
    if arm.spec.backend != "native":
        raise ValueError("run_native needs an Arm built with backend = \"native\"")
    ks = [_keys(int(s)) for s in seeds]
    vib_keys = jnp.stack([k[3] for k in ks])
    forces0 = np.asarray(_vib_batch(loop, vib_keys, jnp.int32(0)), float)
    states, obs = [], []
    for i in range(B):
        s = rarm.reset(arm, ks[i][0])
        s, o = rarm.step_native(arm, s, np.zeros(5, np.int32), forces0[i])
        states.append(s)
        obs.append(o)
    user = jnp.asarray(np.stack([loop.pipe.user_input(t) for t in targets]))
    trem_keys = jnp.stack([k[4] for k in ks])
    sensor = _init_batch(loop)(jnp.stack([k[1] for k in ks]), trem_keys, jnp.asarray(np.stack([o.cam_pos for o in obs])),
                               jnp.asarray(np.stack([o.cam_mat for o in obs])))
    net_state = _stack([loop.pipe.net.state] * B)
    bin_keys = jnp.stack([k[2] for k in ks])
    think = _think_batch(loop)
    nbytes = (sum(loop.sizes) + 7) // 8
    log = StepLog(np.zeros((B, T, nbytes), np.uint8), np.full((B, T, 3), np.nan), np.zeros((B, T), bool),
                  np.full((B, T), -1, np.int32), np.zeros((B, T), bool), np.zeros((B, T), bool))
    done = np.array([bool(o.bad) for o in obs])
    for t in range(T):
        if done.all():
            break
        cam_pos = np.stack([o.cam_pos for o in obs])
        cam_mat = np.stack([o.cam_mat for o in obs])
        contact = np.array([bool(o.contact) for o in obs])
        net_state, sensor, actor, packed, forces = think(net_state, sensor, bin_keys, trem_keys, vib_keys,
                                                         jnp.int32(t + 1), cam_pos, cam_mat, user, contact, done)
        actor, packed, forces = np.asarray(actor), np.asarray(packed), np.asarray(forces, float)
        for i in np.flatnonzero(~done):
            s = perturb(i, t, states[i]) if perturb else states[i]
            states[i], obs[i] = rarm.step_native(arm, s, actor[i], forces[i])
            o = obs[i]
            log.packed[i, t] = packed[i]
            log.tip[i, t] = o.tip_pos
            log.contact[i, t], log.socket[i, t], log.bad[i, t] = bool(o.contact), int(o.socket), bool(o.bad)
            log.active[i, t] = True
            if o.contact or o.bad:
                done[i] = True
    return log


class _Arrays(NamedTuple):
    """The Loop's arrays that a compiled step reads: passed as arguments, not baked in as constants."""
    board: socketboard.Board
    cam: camera.Camera
    dvs_params: dvs.DVSParams
    net_params: object


def _arrays(loop: Loop) -> _Arrays:
    return _Arrays(loop.board, loop.cam, loop.dvs_params, loop.pipe.net.params)


def _with_arrays(loop: Loop, a: _Arrays) -> Loop:
    """`loop` reading the (traced) arrays `a`. Constants inside a compiled program are simplified
    differently for different batch sizes (XLA folds the camera's pixel-ray arithmetic in one program
    and not in another: 1-ulp differences that flip DVS events hundreds of steps later), so arrays
    enter as arguments and a trial's record does not depend on the batch it ran in."""
    net = dataclasses.replace(loop.pipe.net, params=a.net_params)
    return dataclasses.replace(loop, board=a.board, cam=a.cam, dvs_params=a.dvs_params,
                               pipe=dataclasses.replace(loop.pipe, net=net))


@partial(jax.jit, static_argnums=0)
def _init_batch_jit(loop, arrays, keys, trem_keys, cam_pos, cam_mat):
    return jax.vmap(partial(_init_sensor, _with_arrays(loop, arrays)))(keys, trem_keys, cam_pos, cam_mat)


def _init_batch(loop: Loop):
    return partial(_init_batch_jit, loop, _arrays(loop))


@partial(jax.jit, static_argnums=0)
def _think_batch_jit(loop, arrays, net_state, sensor, bin_keys, trem_keys, vib_keys, t, cam_pos, cam_mat, user,
                     contact, done):
    keys = jax.vmap(lambda k: jax.random.fold_in(k, t))(bin_keys)
    think = partial(_think, _with_arrays(loop, arrays))
    out = jax.vmap(think, in_axes=(0, 0, 0, 0, None, 0, 0, 0, 0, 0))(
        net_state, sensor, keys, trem_keys, t.astype(jnp.float32), cam_pos, cam_mat, user, contact, done)
    return out + (jax.vmap(lambda k: _vib(loop.arm, k, t))(vib_keys),)


def _vib(arm: rarm.Arm, k_vib, t):
    """Vibration forces f[n_sub, 3] of arm step t (t = 0: the settle step), same on both backends."""
    return rarm.ctl.vibration_forces(jax.random.fold_in(k_vib, t), arm.spec.n_substeps, arm.spec.ctrl.vibration_std)


@partial(jax.jit, static_argnums=0)
def _vib_batch(loop, vib_keys, t):
    return jax.vmap(lambda k: _vib(loop.arm, k, t))(vib_keys)


def _think_batch(loop: Loop):
    """The batch's DVS + pipeline step: one jitted, vmapped call (compiled once per Loop and batch size)."""
    return partial(_think_batch_jit, loop, _arrays(loop))


# ------------------------------------------------------------------------------ MJX backend
SEGMENT = 100  # control steps per device call of `run_mjx` (2 s of trial time)


class _MJXCarry(NamedTuple):
    """One trial's state between segments (pure JAX; a leading [B] axis when batched)."""
    arm: rarm.ArmState
    cam_pos: jax.Array
    cam_mat: jax.Array
    contact: jax.Array
    net: object
    sensor: dvs.DVSState
    done: jax.Array
    keys: jax.Array   # (bins, vibration, tremor) PRNG keys
    user: jax.Array


def _mjx_start(loop: Loop, key, user) -> _MJXCarry:
    """Reset, settle step and sensor init of one trial (the same draws as `run_native`)."""
    arm = loop.arm
    k_reset, k_init, k_bins, k_vib, k_trem = jax.random.split(key, 5)
    s = rarm.reset(arm, k_reset)
    s, o = rarm.step_mjx(arm, s, jnp.zeros(5, jnp.int32), _vib(arm, k_vib, 0))
    sensor = _init_sensor(loop, k_init, k_trem, o.cam_pos, o.cam_mat)
    return _MJXCarry(s, o.cam_pos, o.cam_mat, o.contact, loop.pipe.net.state, sensor, o.bad,
                     jnp.stack([k_bins, k_vib, k_trem]), user)


def _mjx_steps(loop: Loop, steps: int, c: _MJXCarry, t0) -> tuple[_MJXCarry, tuple]:
    """Control steps t0 .. t0 + steps - 1 of one trial as a `lax.scan`; finished trials freeze."""
    arm = loop.arm
    k_bins, k_vib, k_trem = c.keys

    def body(c, t):
        ns, sens, actor, packed = _think(loop, c.net, c.sensor, jax.random.fold_in(k_bins, t + 1), k_trem,
                                         (t + 1).astype(jnp.float32), c.cam_pos, c.cam_mat, c.user, c.contact,
                                         c.done)
        s2, o = rarm.step_mjx(arm, c.arm, actor, _vib(arm, k_vib, t + 1))
        keep = lambda a, b: jax.tree.map(lambda x, y: jnp.where(c.done, x, y), a, b)  # noqa: E731
        active = ~c.done
        out = (packed, o.tip_pos, o.contact & active, jnp.where(active, o.socket, -1), o.bad & active, active)
        c2 = c._replace(arm=keep(c.arm, s2), cam_pos=keep(c.cam_pos, o.cam_pos), cam_mat=keep(c.cam_mat, o.cam_mat),
                        contact=jnp.where(c.done, c.contact, o.contact), net=ns, sensor=sens,
                        done=c.done | o.contact | o.bad)
        return c2, out

    return jax.lax.scan(body, c, t0 + jnp.arange(steps, dtype=jnp.int32))


def _with_device_arrays(loop: Loop, arrays: _Arrays, arm: rarm.Arm) -> Loop:
    """`_with_arrays`, and the arm's model and arrays traced too (the MJX path)."""
    return dataclasses.replace(_with_arrays(loop, arrays), arm=arm)


@partial(jax.jit, static_argnums=0)
def _mjx_start_batch(loop, arrays, arm, keys, user):
    return jax.vmap(partial(_mjx_start, _with_device_arrays(loop, arrays, arm)))(keys, user)


@partial(jax.jit, static_argnums=(0, 1))
def _mjx_steps_batch(loop, steps, arrays, arm, carry, t0):
    return jax.vmap(partial(_mjx_steps, _with_device_arrays(loop, arrays, arm), steps), in_axes=(0, None))(carry, t0)


def run_mjx(loop: Loop, seeds, targets, steps: int | None = None, segment: int = SEGMENT,
            progress: Callable[[int, int, int], None] | None = None) -> StepLog:
    """Run a batch of closed-loop trials on device (MJX physics); `steps` overrides the time limit.

    The scan runs `segment` control steps per device call and stops as soon as every trial has
    ended (contact or bad physics), so a sweep whose trials all finish early costs only the steps it
    needs and its per-step logs leave the device segment by segment. `progress(t, total, n_done)`
    is called after each segment.
    """
    if loop.arm.spec.backend != "mjx":
        raise ValueError("run_mjx needs an Arm built with backend = \"mjx\"")
    total = steps or loop.steps
    keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])
    user = jnp.asarray(np.stack([loop.pipe.user_input(t) for t in targets]))
    (keys, user), n = sharding.shard_batch((keys, user))  # trials spread over all devices
    arrays = _arrays(loop)
    carry = _mjx_start_batch(loop, arrays, loop.arm, keys, user)
    seg = max(1, min(segment, total))
    parts, t = [], 0
    while t < total:
        carry, out = _mjx_steps_batch(loop, seg, arrays, loop.arm, carry, jnp.int32(t))
        parts.append([np.asarray(a)[:n] for a in out])
        t += seg
        done = np.asarray(carry.done)[:n]
        if progress is not None:
            progress(min(t, total), total, int(done.sum()))
        if done.all():
            break
    packed, tip, contact, sock, bad, active = (np.concatenate(a, axis=1)[:, :total] for a in zip(*parts))
    log = StepLog(np.zeros((n, total) + packed.shape[2:], np.uint8), np.full((n, total, 3), np.nan),
                  np.zeros((n, total), bool), np.full((n, total), -1, np.int32), np.zeros((n, total), bool),
                  np.zeros((n, total), bool))
    k = packed.shape[1]
    log.packed[:, :k], log.tip[:, :k], log.contact[:, :k] = packed, tip, contact
    log.socket[:, :k], log.bad[:, :k], log.active[:, :k] = sock, bad, active
    return log


def run_batch(loop: Loop, seeds, targets, **kw) -> StepLog:
    """Dispatch on the arm's backend."""
    fn = run_mjx if loop.arm.spec.backend == "mjx" else run_native
    return fn(loop, seeds, targets, **kw)


# ------------------------------------------------------------------------------ records
def unpack(loop: Loop, packed: np.ndarray) -> dict[str, np.ndarray]:
    """uint8[T, nbytes] -> population -> bool[T, *shape]."""
    return unpack_spikes(loop.pipe.net.spec, loop.pops, packed)


class EnergyModel(NamedTuple):
    hw: object
    calibration: object
    partition: object


def make_energy_model(net) -> EnergyModel:
    """Loihi 2 hardware, calibration and partition of `net`, built once per sweep."""
    from neurojax.loihi.energy import calibrate
    from neurojax.loihi.hardware import load_hardware
    from neurojax.loihi.partition import partition
    hw = load_hardware()
    return EnergyModel(hw, calibrate(hw), partition(net, hw))


def trial_energy_mj(loop: Loop, spikes: dict[str, np.ndarray], energy: EnergyModel, max_steps: int = 400) -> float:
    """Loihi 2 energy of one trial (mJ) from its recorded spikes (`energy_per_trial`).

    The model's cost is a sum of per-step costs, so for trials longer than `max_steps` every k-th
    step is costed and the sum scaled by k (an unbiased estimate; costing 3000 steps takes ~40 s).
    """
    from neurojax.loihi.report import energy_per_trial
    T = next(iter(spikes.values())).shape[0]
    k = max(1, -(-T // max_steps))
    sub = {p: v[k - 1::k] for p, v in spikes.items()}
    n = next(iter(sub.values())).shape[0]
    return energy_per_trial(loop.pipe.net, sub, energy.hw, energy.calibration, energy.partition) * T / n


def inside_polygon(xy, corners) -> bool:
    """True when the point xy lies inside (or on the edge of) the convex polygon `corners` [k, 2], either winding."""
    c, p = np.asarray(corners, np.float64), np.asarray(xy, np.float64)
    e = np.roll(c, -1, axis=0) - c
    cross = e[:, 0] * (p[1] - c[:, 1]) - e[:, 1] * (p[0] - c[:, 0])
    return bool((cross >= 0).all() or (cross <= 0).all())


def strict_successes(contact: bool, xy_mm, offset_mm: float, outline_mm, radius_mm: float) -> dict:
    """The two stricter readings of a first contact beside `success` (footprint on the perimeter).

    success_outline: the plug's centre `xy_mm` inside the target's painted outline `outline_mm`
    (corners [k, 2], `socketboard.socket_outlines`); success_4mm: within `radius_mm` of the target's
    centre (`offset_mm`; `controller.success_radius`, the paper's sigma = 4 mm insertion search).
    """
    ok = bool(contact) and bool(np.isfinite(np.asarray(xy_mm, np.float64)).all())
    return {"success_outline": ok and inside_polygon(xy_mm, outline_mm),
            "success_4mm": ok and bool(offset_mm <= radius_mm)}


def record(loop: Loop, log: StepLog, i: int, target: str, energy: EnergyModel | None = None) -> dict:
    """One trial's record (docs/trials.md, "Record fields") from row i of a StepLog."""
    from neurojax.paper.timeline import (peak_sockets, score_classifications, seen_sockets, socket_counts,
                                         timeline)
    classes, arm = loop.pipe.classes, loop.arm
    n = int(log.active[i].sum())
    spikes = unpack(loop, log.packed[i, :n])
    counts = socket_counts(spikes["selective"], loop.labels, len(classes)) if n else None
    tl = timeline(spikes, classes, None, loop.pipe.classifier_out, loop.pipe.cfg.run.peak_min, counts=counts) if n else None
    ti = classes.index(target)
    hit = np.flatnonzero(log.contact[i, :n])
    c = int(hit[0]) if hit.size else None
    tip = log.tip[i, c] if c is not None else np.full(3, np.nan)
    sock = int(log.socket[i, c]) if c is not None else -1
    centre = np.asarray(arm.socket_rects)[ti, :2]
    cls_list, correct = [], 0
    if tl:
        seen = seen_sockets(peak_sockets(counts, loop.pipe.cfg.run.peak_min), tl["visited"], tl["visit_steps"], classes)
        cls_list, correct = score_classifications(tl["classifications"], seen, classes, tl["eb2_onset_step"])
    e_mj = float("nan")
    if energy is not None and n:
        e_mj = trial_energy_mj(loop, spikes, energy)
    dt = arm.spec.control_dt
    offset_mm = float(np.hypot(*(tip[:2] - centre)) * 1e3)
    outline_mm = socketboard.socket_outlines(loop.rig.scene)[socketboard.SOCKETS.index(target)] * 1e3
    return {
        "success": bool(sock == ti),
        **strict_successes(c is not None, tip[:2] * 1e3, offset_mm, outline_mm, arm.spec.ctrl.success_radius * 1e3),
        "contact": c is not None,
        "contact_socket": classes[sock] if sock >= 0 else "",
        "contact_x_mm": float(tip[0] * 1e3), "contact_y_mm": float(tip[1] * 1e3),
        "offset_mm": offset_mm,
        "time_to_contact_s": float((c + 1) * dt) if c is not None else float("nan"),
        "steps": n,
        "visited": tl["visited"] if tl else [],
        "classifications": cls_list,
        "n_classifications": len(cls_list),
        "n_correct": correct,
        "classification_correct_fraction": correct / len(cls_list) if cls_list else float("nan"),
        "eb1_cos_step": tl["cos_step"] if tl else None,
        "eb2_onset_step": tl["eb2_onset_step"] if tl else None,
        "spike_counts": {k: int(np.count_nonzero(v)) for k, v in spikes.items()},
        "energy_mj": e_mj,
        "bad": bool(log.bad[i, :max(n, 1)].any()),
    }
