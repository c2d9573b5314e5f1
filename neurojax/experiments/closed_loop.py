"""Closed-loop trials: batches of `Env` trials on two backends, and the record of each trial.

- "native": C MuJoCo per trial in Python; the DVS + pipeline step (`env.think`) for the whole batch
  is one jitted, vmapped device call per control step.
- "mjx": `env.step` scanned over steps (finished trials freeze), vmapped over trials, run
  `SEGMENT` steps per device call until every trial has ended. For the GPU: on a CPU MJX is
  ~3000x slower than C MuJoCo. `run_points` vmaps it over a stack of environments too.
Both record the same per-step arrays (packed spikes of every population, tip position, contact,
socket, bad), so the host-side record builder is shared.
"""
from __future__ import annotations

from functools import partial
from typing import Callable, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import sharding
from neurojax.engine.pytree import program_key
from neurojax.engine.network import unpack_spikes
from neurojax.experiments.env import Env, EnvState, init_sensor, reset, step, think, trial_keys, vibration
from neurojax.paper import reference
from robot import arm as rarm
from robot import socketboard

PAPER = reference.trials()  # the paper's simulated closed-loop figures (configs/paper_results.toml)


class StepLog(NamedTuple):
    """Per-step arrays of a batch of trials ([B, T, ...]; host numpy)."""
    packed: np.ndarray   # uint8[B, T, nbytes] spikes of every population (np.packbits of `Env.pops`)
    tip: np.ndarray      # f64[B, T, 3] plug tip after the step's physics (m, world)
    contact: np.ndarray  # bool[B, T]
    socket: np.ndarray   # int32[B, T] socket under the plug at contact, else -1
    bad: np.ndarray      # bool[B, T]
    active: np.ndarray   # bool[B, T] the trial was still running at this step (servo phase)
    push: np.ndarray | None = None    # f32[B, T] N, the step's largest downward FT push
    search: np.ndarray | None = None  # bool[B, T] the step was an insertion search step (MJX insertion phase)


# ------------------------------------------------------------------------------ native backend
def _stack(trees):
    return jax.tree.map(lambda *a: jnp.stack(a), *trees)


def _empty_log(B: int, T: int, nbytes: int) -> StepLog:
    return StepLog(np.zeros((B, T, nbytes), np.uint8), np.full((B, T, 3), np.nan), np.zeros((B, T), bool),
                   np.full((B, T), -1, np.int32), np.zeros((B, T), bool), np.zeros((B, T), bool),
                   np.zeros((B, T), np.float32), np.zeros((B, T), bool))


@jax.jit
def init_sensors(env: Env, keys, trem_keys, cam_pos, cam_mat):
    """`env.init_sensor` of a batch of trials (one jitted call)."""
    return jax.vmap(partial(init_sensor, env))(keys, trem_keys, cam_pos, cam_mat)


@jax.jit
def vibrations(env: Env, vib_keys, t):
    """`env.vibration` of a batch of trials at arm step t."""
    return jax.vmap(lambda k: vibration(env, k, t))(vib_keys)


@jax.jit
def think_batch(env: Env, net_state, sensor, bin_keys, trem_keys, vib_keys, t, cam_pos, cam_mat, user, contact,
                done):
    """The batch's DVS + pipeline step and the next arm step's vibration forces: one jitted call.

    The environment's arrays enter as arguments, not as constants: XLA simplifies constants
    differently for different batch sizes (1-ulp differences in the camera's pixel rays that flip
    DVS events hundreds of steps later), so a trial's record does not depend on its batch.
    """
    keys = jax.vmap(lambda k: jax.random.fold_in(k, t))(bin_keys)
    out = jax.vmap(partial(think, env), in_axes=(0, 0, 0, 0, None, 0, 0, 0, 0, 0))(
        net_state, sensor, keys, trem_keys, t.astype(jnp.float32), cam_pos, cam_mat, user, contact, done)
    return out + (jax.vmap(lambda k: vibration(env, k, t))(vib_keys),)


def run_native(env: Env, seeds, targets, perturb: Callable | None = None, on_end: Callable | None = None) -> StepLog:
    """Run a batch of closed-loop trials with C MuJoCo physics (one trial at a time on the host).

    Args: seeds: int per trial (all randomness: reset noise, DVS, vibration); targets: socket names.
      perturb: optional `(trial, step, ArmState) -> ArmState` applied before each arm step (tests:
      inject NaN to check that a bad trial is recorded, not raised). on_end: optional
      `(trial, step, ArmState, ArmObs)` called once when a trial ends by contact or bad physics.
    Returns: the batch's `StepLog`.
    """
    arm, B, T = env.arm, len(seeds), env.steps
    if arm.spec.backend != "native":
        raise ValueError("run_native needs an Arm built with backend = \"native\"")
    ks = [trial_keys(int(s)) for s in seeds]
    vib_keys = jnp.stack([k[3] for k in ks])
    forces0 = np.asarray(vibrations(env, vib_keys, jnp.int32(0)), float)
    states, obs = [], []
    for i in range(B):
        s, o = rarm.step_native(arm, rarm.reset(arm, ks[i][0]), np.zeros(5, np.int32), forces0[i])
        states.append(s)
        obs.append(o)
    user = jnp.asarray(np.stack([env.pipe.user_input(t) for t in targets]))
    trem_keys = jnp.stack([k[4] for k in ks])
    sensor = init_sensors(env, jnp.stack([k[1] for k in ks]), trem_keys, jnp.asarray(np.stack([o.cam_pos for o in obs])),
                          jnp.asarray(np.stack([o.cam_mat for o in obs])))
    net_state = _stack([env.pipe.net.state] * B)
    bin_keys = jnp.stack([k[2] for k in ks])
    log = _empty_log(B, T, (sum(env.sizes) + 7) // 8)
    done = np.array([bool(o.bad) for o in obs])
    for t in range(T):
        if done.all():
            break
        cam_pos = np.stack([o.cam_pos for o in obs])
        cam_mat = np.stack([o.cam_mat for o in obs])
        contact = np.array([bool(o.contact) for o in obs])
        net_state, sensor, actor, packed, forces = think_batch(env, net_state, sensor, bin_keys, trem_keys, vib_keys,
                                                               jnp.int32(t + 1), cam_pos, cam_mat, user, contact, done)
        actor, packed, forces = np.asarray(actor), np.asarray(packed), np.asarray(forces, float)
        for i in np.flatnonzero(~done):
            s = perturb(i, t, states[i]) if perturb else states[i]
            states[i], obs[i] = rarm.step_native(arm, s, actor[i], forces[i])
            o = obs[i]
            log.packed[i, t] = packed[i]
            log.tip[i, t] = o.tip_pos
            log.contact[i, t], log.socket[i, t], log.bad[i, t] = bool(o.contact), int(o.socket), bool(o.bad)
            log.active[i, t], log.push[i, t] = True, float(o.push_max)
            if o.contact or o.bad:
                done[i] = True
                if on_end is not None:
                    on_end(i, t, states[i], o)
    return log


def run_native_insertion(env: Env, seeds, targets, seconds: float,
                         perturb: Callable | None = None) -> tuple[StepLog, list]:
    """`run_native`, then from each trial's first contact the insertion search for up to `seconds`;
    returns the StepLog and each trial's `insertion_phase.InsertionResult` (None without a contact).

    The search draws its gaussian points from the trial's seed and runs without the camera vibration
    forces unless `insertion.vibrate` (then it continues the trial's); docs/robot.md "Insertion".
    """
    from robot import insertion_phase
    out: list = [None] * len(seeds)
    vib_keys = jnp.stack([trial_keys(int(s))[3] for s in seeds])
    index = {name: socketboard.SOCKETS.index(name) for name in set(targets)}
    actor = spiking_actor(env.arm.spec.insertion)

    def search(i, t, state, obs):
        if bool(obs.bad):
            return
        n_sub = env.arm.spec.n_substeps
        forces = ((lambda k: np.asarray(vibrations(env, vib_keys[i:i + 1], jnp.int32(t + 2 + k))[0], float))
                  if env.arm.spec.insertion.vibrate else (lambda k: np.zeros((n_sub, 3))))
        out[i] = insertion_phase.run_insertion(env.arm, state, obs, index[targets[i]], seconds,
                                               np.random.default_rng([int(seeds[i]), 1]), forces, actor)

    return run_native(env, seeds, targets, perturb, on_end=search), out


def spiking_actor(cfg) -> Callable | None:
    """The fixed-point spiking insertion actor of `insertion.actor_weights` as an `insertion_phase.Actor`,
    or None for `insertion.policy = "classical"`."""
    if cfg.policy != "spiking":
        return None
    from neurojax.paper import insertion_actor
    return partial(insertion_actor.policy, insertion_actor.load_actor(cfg.actor_weights or None))


def insertion_from_log(env: Env, log: StepLog, i: int, target: str):
    """Trial i's `insertion_phase.InsertionResult` from an MJX log with the insertion phase (`Env.search_steps`),
    by the native loop's rules; None without a contact (or with bad physics at it)."""
    from robot import insertion as ins
    from robot.insertion_phase import InsertionResult
    hit = np.flatnonzero(log.contact[i])
    if not hit.size or log.bad[i, hit[0]]:
        return None
    c, cfg, dt = int(hit[0]), env.arm.spec.insertion, env.arm.spec.control_dt
    n = int(log.search[i].sum())               # the search steps, c + 1 .. c + n
    tips, push = log.tip[i, c + 1:c + 1 + n].astype(float), log.push[i, c + 1:c + 1 + n].astype(float)
    bad = bool(log.bad[i, c + 1:c + 1 + n].any())
    hole = np.asarray(env.arm.spec.holes[socketboard.SOCKETS.index(target)])
    done = not bad and bool(ins.inserted(cfg, hole, log.tip[i, c + n]))
    return InsertionResult(done, n * dt if done else float("nan"), float(push[1:].max()) if n > 1 else 0.0,
                           max(float(log.push[i, c]), float(push[0]) if n else 0.0), bad, tips, push)


def insertion_record(results: list, i: int) -> dict:
    """The insertion fields of trial i's record (docs/trials.md; False / NaN without a contact)."""
    r = results[i]
    if r is None:
        return {"inserted": False, "insertion_time_s": float("nan"), "peak_force_n": float("nan"),
                "impact_force_n": float("nan")}
    return {"inserted": bool(r.inserted), "insertion_time_s": float(r.time_s), "peak_force_n": float(r.peak_force_n),
            "impact_force_n": float(r.impact_force_n)}


# ------------------------------------------------------------------------------ MJX backend
SEGMENT = 100  # control steps per device call of `run_mjx` (2 s of trial time)


def rollout(env: Env, state: EnvState, steps: int) -> tuple[EnvState, object]:
    """`steps` control steps of one trial as a `lax.scan` of `env.step`; returns the state and each step's out."""
    def body(s, _):
        s = step(env, s)
        return s, s.out
    return jax.lax.scan(body, state, None, length=steps)


def _reset_trials(env, keys, user):
    return jax.vmap(partial(reset, env))(keys, user)


def _rollout_trials(env, state, steps):
    return jax.vmap(partial(rollout, env, steps=steps))(state)


_reset_trials_jit = jax.jit(_reset_trials)
_rollout_trials_jit = jax.jit(_rollout_trials, static_argnums=2)
_reset_points_jit = jax.jit(jax.vmap(_reset_trials, (0, None, None)))
_rollout_points_jit = jax.jit(lambda envs, state, steps: jax.vmap(partial(_rollout_trials, steps=steps))(envs, state),
                              static_argnums=2)


def _segments(start, advance, total: int, segment: int, n: int, lead: int,
              progress: Callable[[int, int, int], None] | None) -> list[np.ndarray]:
    """Run `advance(state, steps)` segment by segment from `start()` until every trial has ended or
    `total` steps; returns each out field [*lead axes, n, <= total, ...] (the first n trials)."""
    state = start()
    seg = max(1, min(segment, total))
    trials = (slice(None),) * lead + (slice(0, n),)
    parts, t = [], 0
    while t < total:
        state, out = advance(state, seg)
        parts.append([np.asarray(a)[trials] for a in out])
        t += seg
        done = np.asarray(state.done)[trials]
        if progress is not None:
            progress(min(t, total), total, int(done.sum()))
        if done.all():
            break
    return [np.concatenate(a, axis=lead + 1)[trials[:-1] + (slice(None), slice(0, total))] for a in zip(*parts)]


def _log(out: list, total: int) -> StepLog:
    """The StepLog [n, total, ...] of a run's stacked outs (trials that ended early pad the rest)."""
    packed, tip, contact, sock, bad, active, push, search = out
    n, k = packed.shape[:2]
    log = _empty_log(n, total, packed.shape[2])
    log.packed[:, :k], log.tip[:, :k], log.contact[:, :k] = packed, tip, contact
    log.socket[:, :k], log.bad[:, :k], log.active[:, :k] = sock, bad, active
    log.push[:, :k], log.search[:, :k] = push, search
    return log


def _inputs(env: Env, seeds, targets):
    keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])
    user = jnp.asarray(np.stack([env.pipe.user_input(t) for t in targets]))
    return sharding.shard_batch((keys, user))  # trials spread over all devices


def run_mjx(env: Env, seeds, targets, steps: int | None = None, segment: int = SEGMENT,
            progress: Callable[[int, int, int], None] | None = None) -> StepLog:
    """Run a batch of closed-loop trials on device (MJX physics); `steps` overrides the time limit.

    The scan runs `segment` control steps per device call and stops as soon as every trial has
    ended (contact or bad physics), so a sweep whose trials all finish early costs only the steps it
    needs and its per-step logs leave the device segment by segment. `progress(t, total, n_done)`
    is called after each segment.
    """
    if env.arm.spec.backend != "mjx":
        raise ValueError("run_mjx needs an Arm built with backend = \"mjx\"")
    total = (steps or env.steps) + env.search_steps
    (keys, user), n = _inputs(env, seeds, targets)
    out = _segments(lambda: _reset_trials_jit(env, keys, user), lambda s, k: _rollout_trials_jit(env, s, k),
                    total, segment, n, 0, progress)
    return _log(out, total)


def stack_envs(envs: Sequence[Env]) -> Env:
    """One Env whose arrays carry a leading points axis (environments of one structure: the same
    static configs and array shapes, as a scan's points that change only parameter values)."""
    leaves0, tree0 = jax.tree.flatten(envs[0])
    for i, e in enumerate(envs[1:], 1):
        leaves = jax.tree.leaves(e)
        if len(leaves) != len(leaves0) or any(np.shape(a) != np.shape(b) or jnp.result_type(a) != jnp.result_type(b)
                                             for a, b in zip(leaves, leaves0)):
            raise ValueError(f"environment {i} has another structure than environment 0; it cannot be stacked")
    return jax.tree.unflatten(tree0, [jnp.stack(a) for a in zip(*(jax.tree.leaves(e) for e in envs))])


def run_points(envs: Sequence[Env], seeds, targets, steps: int | None = None, segment: int = SEGMENT,
               progress: Callable[[int, int, int], None] | None = None) -> list[StepLog]:
    """`run_mjx` of the same trials in each of `envs` (points of one structure), all in one vmapped
    program; returns one StepLog per environment. The first environment's static part (configs,
    wiring) serves all: only array values may differ, which `stack_envs` checks by shape."""
    env0 = envs[0]
    if env0.arm.spec.backend != "mjx":
        raise ValueError("run_points needs Arms built with backend = \"mjx\"")
    total = (steps or env0.steps) + env0.search_steps
    stacked = stack_envs(envs)
    (keys, user), n = _inputs(env0, seeds, targets)
    out = _segments(lambda: _reset_points_jit(stacked, keys, user),
                    lambda s, k: _rollout_points_jit(stacked, s, k),
                    total, segment, n, 1, progress)
    return [_log([a[p] for a in out], total) for p in range(len(envs))]


def structure_key(env: Env) -> str:
    """`program_key` of one MJX trial's reset and step: environments with equal keys run the same
    program, so `run_points` may stack them."""
    user = jnp.zeros(len(env.pipe.classes), bool)
    return program_key(lambda e, k, u: step(e, reset(e, k, u)), env, jax.random.PRNGKey(0), user)


def run_envs(envs: Sequence[Env], seeds, targets, **kw) -> list[StepLog]:
    """The same trials in each environment: on MJX, environments of one structure run together
    (`run_points`, one program per structure); on the native backend one after the other."""
    if len(envs) < 2 or envs[0].arm.spec.backend != "mjx":
        return [run_batch(e, seeds, targets, **kw) for e in envs]
    groups: dict[str, list[int]] = {}
    for i, e in enumerate(envs):
        groups.setdefault(structure_key(e), []).append(i)
    logs: list = [None] * len(envs)
    for idx in groups.values():
        for i, log in zip(idx, run_points([envs[i] for i in idx], seeds, targets, **kw)):
            logs[i] = log
    return logs


def run_batch(env: Env, seeds, targets, **kw) -> StepLog:
    """Dispatch on the arm's backend."""
    fn = run_mjx if env.arm.spec.backend == "mjx" else run_native
    return fn(env, seeds, targets, **kw)


# ------------------------------------------------------------------------------ records
def unpack(env: Env, packed: np.ndarray) -> dict[str, np.ndarray]:
    """uint8[T, nbytes] -> population -> bool[T, *shape]."""
    return unpack_spikes(env.pipe.net.spec, env.pops, packed)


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


def trial_energy_mj(env: Env, spikes: dict[str, np.ndarray], energy: EnergyModel, max_steps: int = 400) -> float:
    """Loihi 2 energy of one trial (mJ) from its recorded spikes (`energy_per_trial`).

    The model's cost is a sum of per-step costs, so for trials longer than `max_steps` every k-th
    step is costed and the sum scaled by k (an unbiased estimate; costing 3000 steps takes ~40 s).
    """
    from neurojax.loihi.report import energy_per_trial
    T = next(iter(spikes.values())).shape[0]
    k = max(1, -(-T // max_steps))
    sub = {p: v[k - 1::k] for p, v in spikes.items()}
    n = next(iter(sub.values())).shape[0]
    return energy_per_trial(env.pipe.net, sub, energy.hw, energy.calibration, energy.partition) * T / n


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


def record(env: Env, log: StepLog, i: int, target: str, energy: EnergyModel | None = None) -> dict:
    """One trial's record (docs/trials.md, "Record fields") from row i of a StepLog."""
    from neurojax.paper.timeline import (peak_sockets, score_classifications, seen_sockets, socket_counts,
                                         timeline)
    classes, arm = env.pipe.classes, env.arm
    n = int(log.active[i].sum())
    spikes = unpack(env, log.packed[i, :n])
    counts = socket_counts(spikes["selective"], env.labels, len(classes)) if n else None
    tl = timeline(spikes, classes, None, env.pipe.classifier_out, env.pipe.cfg.run.peak_min, counts=counts) if n else None
    ti = classes.index(target)
    hit = np.flatnonzero(log.contact[i, :n])
    c = int(hit[0]) if hit.size else None
    tip = log.tip[i, c] if c is not None else np.full(3, np.nan)
    sock = int(log.socket[i, c]) if c is not None else -1
    centre = np.asarray(arm.socket_rects)[ti, :2]
    cls_list, correct = [], 0
    if tl:
        seen = seen_sockets(peak_sockets(counts, env.pipe.cfg.run.peak_min), tl["visited"], tl["visit_steps"], classes)
        cls_list, correct = score_classifications(tl["classifications"], seen, classes, tl["eb2_onset_step"])
    e_mj = float("nan")
    if energy is not None and n:
        e_mj = trial_energy_mj(env, spikes, energy)
    dt = arm.spec.control_dt
    offset_mm = float(np.hypot(*(tip[:2] - centre)) * 1e3)
    outline_mm = socketboard.socket_outlines(env.rig.scene)[socketboard.SOCKETS.index(target)] * 1e3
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
