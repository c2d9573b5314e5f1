"""The closed-loop environment: arm camera -> DVS -> pipeline -> actor spikes -> arm, one 20 ms step.

`Env` joins the world (`robot`: arm, board, camera, DVS) and the brain (`neurojax.paper`: the
pipeline). It is a pytree: its arrays (arm model, board, camera, DVS and network params) are
leaves and its configs are static, so it enters `jax.jit` and `vmap` as an ordinary argument, and
a stack of environments of one structure (a scan's points) vmaps like a batch of trials.

`reset(env, key, user) -> EnvState` and `step(env, state) -> EnvState` are pure (MJX physics),
in the MuJoCo Playground style; `state.out` holds what the step recorded. One step k (paper
"Simulated Robot", "Visual Servoing", EB2 in "Orchestrating Pipeline"):
  1. the camera poses of the previous step's physics substeps (the camera's motion during that
     20 ms) are rendered and sensed as one DVS bin (`robot.event_camera.frame_bin`);
  2. the 80x80 input spikes, the one-hot target and the previous step's contact flag drive one
     pipeline step;
  3. the actor spikes ([-z, -y, +y, +x, -x]) drive one arm control step, whose camera poses,
     contact and socket feed step k + 1.
Reset takes one settle step with zero actor output, so the first bin has real camera motion. A
trial ends at the first contact (EB2 CoS), when its physics goes bad, or at the time limit; a
finished trial freezes. With an insertion phase (`make_env(..., insertion_s=...)`, the socket holes
on) the first contact instead starts the insertion search inside the same step function: the
pipeline freezes, and the arm follows the search policy of `insertion.policy` (the classical search
or the fixed-point spiking actor, under `insertion.reflexes`) until the plug is in the target's hole,
`insertion_s` have passed, or the physics goes bad (docs/robot.md "Insertion"). The native backend (`closed_loop.run_native`) runs the same `think` with C
MuJoCo physics on the host.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import pytree
from neurojax.engine.network import pack_spikes
from neurojax.paper.wiring import Pipeline
from robot import arm as rarm
from robot import camera, dvs, event_camera, socketboard
from robot import insertion as ins


@pytree.dataclass(data=("arm", "pipe", "board", "cam", "dvs_params", "home_cam", "actor"))
@dataclasses.dataclass(frozen=True, eq=False)
class Env:
    """Everything a closed-loop trial needs (host-built by `make_env`)."""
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
    home_cam: tuple              # camera pose (pos, rot) at the nominal home
    kernel: str                  # DVS bin implementation, resolved from camera.kernel (robot/event_camera.py)
    search_steps: int = 0        # control steps of the insertion search after the first contact (0: none)
    actor: object = None         # the spiking insertion actor's (network, decoder w, decoder b), else None
    actor_cfg: object = None     # its ActorConfig (insertion.policy = "spiking")


class StepOut(NamedTuple):
    """What one step records for one trial."""
    packed: jax.Array    # uint8[nbytes] spikes of every population (`pack_spikes` of `Env.pops`)
    tip: jax.Array       # f[3] plug tip after the step's physics (m, world)
    contact: jax.Array   # bool
    socket: jax.Array    # int32 socket under the plug at contact, else -1
    bad: jax.Array       # bool
    active: jax.Array    # bool, the trial was still running at this step (the servo phase)
    push: jax.Array      # f32 N, the step's largest downward FT push (`ArmObs.push_max`)
    search: jax.Array    # bool, the step was an insertion search step


class Search(NamedTuple):
    """The insertion phase of one trial (its points unused without one)."""
    on: jax.Array        # bool, the search is running
    t0: jax.Array        # int32 control step of the first contact
    centre: jax.Array    # f[2] impact point (m, world)
    points: jax.Array    # f[K, 2] the classical search's points


class EnvState(NamedTuple):
    """One trial's state (a leading [B] axis when batched)."""
    arm: rarm.ArmState
    cam_pos: jax.Array   # f[n_substeps, 3] camera positions of the last step's physics substeps
    cam_mat: jax.Array   # f[n_substeps, 3, 3]
    contact: jax.Array   # bool, the last step's contact
    net: object          # the pipeline's NetState
    sensor: dvs.DVSState
    done: jax.Array      # bool, the trial has ended (contact or bad physics)
    keys: jax.Array      # PRNG keys (bins, vibration, tremor)
    user: jax.Array      # bool[n_classes] one-hot target
    t: jax.Array         # int32 control steps done
    out: StepOut         # what the last step recorded
    search: Search


def make_env(arm: rarm.Arm, pipe: Pipeline, rig: camera.RigConfig, time_limit_s: float,
             insertion_s: float | None = None) -> Env:
    """Build an `Env` (host side); `insertion_s`: search after the first contact for up to this long (s).
    Raises ValueError on a bad time limit or sub-sample count, or an insertion without the socket holes."""
    from neurojax.experiments.home_pose import socket_labels
    n_phys, n_sub = arm.spec.n_substeps, rig.dvs.n_sub
    if tuple(pipe.classes) != socketboard.SOCKETS:
        raise ValueError(f"the network's classes {pipe.classes} are not the world's sockets {socketboard.SOCKETS}")
    if n_sub > n_phys:
        raise ValueError(f"dvs.n_sub = {n_sub} exceeds the arm's {n_phys} physics substeps per control step")
    if not time_limit_s > 0:
        raise ValueError(f"time limit must be > 0 s, got {time_limit_s}")
    if insertion_s is not None and not (arm.spec.insertion.enabled and insertion_s > 0):
        raise ValueError(f"an insertion phase needs insertion.enabled = true and a time > 0 s, got "
                         f"enabled = {arm.spec.insertion.enabled}, {insertion_s} s")
    if abs(rig.dvs.bin_ms * 1e-3 - arm.spec.control_dt) > 1e-9:
        raise ValueError(f"dvs.bin_ms = {rig.dvs.bin_ms} must equal the control step {arm.spec.control_dt * 1e3} ms")
    # sub-sample j sits at the end of equal parts of the bin: physics substep round((j+1) n_phys / n_sub) - 1
    sub_idx = tuple(int(round((j + 1) * n_phys / n_sub)) - 1 for j in range(n_sub))
    cam = camera.make_camera(rig.camera)
    pops = tuple(pipe.net.spec.populations)
    sizes = tuple(int(pipe.net.spec.populations[k].size) for k in pops)
    home = rarm.forward_kinematics(arm, arm.home_q)
    return Env(arm, pipe, rig, socketboard.make_board(rig.scene), cam,
               dvs.make_params(rig.dvs, cam.height, cam.width), sub_idx,
               int(math.ceil(time_limit_s / arm.spec.control_dt - 1e-9)), pops, sizes,
               socket_labels(rig, tuple(pipe.cfg.input.shape)),
               (np.asarray(home.cam_pos), np.asarray(home.cam_mat)),
               event_camera.resolve_kernel(rig.camera.kernel),
               int(round(insertion_s / arm.spec.control_dt)) if insertion_s else 0,
               *(_spiking_actor(arm.spec.insertion) if insertion_s else (None, None)))


def _spiking_actor(cfg) -> tuple:
    """The deployed spiking insertion actor of `insertion.actor_weights` as ((network, decoder w, decoder b),
    ActorConfig), or (None, None) for the classical search."""
    if cfg.policy != "spiking":
        return None, None
    from neurojax.paper import insertion_actor
    a = insertion_actor.load_actor(cfg.actor_weights or None)
    return (a.net, jnp.asarray(a.weights.dec_w), jnp.asarray(a.weights.dec_b)), a.weights.model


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


def trial_keys(seed: int):
    """Per-trial keys: (reset, sensor init, sensor bins, vibration, camera tremor)."""
    return jax.random.split(jax.random.PRNGKey(seed), 5)


def vibration(env: Env, k_vib, t):
    """Vibration forces f[n_sub, 3] of arm step t (t = 0: the settle step), the same on both backends."""
    spec = env.arm.spec
    return rarm.ctl.vibration_forces(spec.ctrl, k_vib, t, spec.n_substeps, spec.timestep)


def poses(env: Env, cam_pos, cam_mat, k_tremor, t) -> camera.Pose:
    """DVS sub-sample poses of control step t from its physics-substep camera poses.

    With the default white vibration forces it adds the camera's own vibration on its mount (`[tremor]`
    of the rig, the same 100 Hz model as the home-pose runs): white forces move the camera only
    ~0.05 mm within a 20 ms bin, too slow to make edge events by themselves. With
    `controller.vibration = "vibrator"` the physics shakes the camera and no tremor is added.
    NaN poses (a bad trial, frozen anyway) are replaced by the home pose so nothing turns NaN.
    """
    idx = np.array(env.sub_idx)
    pos, rot = jnp.asarray(cam_pos, jnp.float32)[idx], jnp.asarray(cam_mat, jnp.float32)[idx]
    ok = jnp.isfinite(pos).all() & jnp.isfinite(rot).all()
    hp, hr = (jnp.asarray(a, jnp.float32) for a in env.home_cam)
    pos, rot = jnp.where(ok, pos, hp), jnp.where(ok, rot, hr)
    if env.arm.spec.ctrl.vibration == "vibrator":
        return camera.Pose(pos, rot)
    tr = camera.make_tremor(env.rig.tremor, k_tremor)
    times = t * env.arm.spec.control_dt + jnp.asarray(idx, jnp.float32) * env.arm.spec.timestep
    w = 2 * math.pi * tr.freq * times[:, None] + tr.phase
    off = tr.amp * jnp.concatenate([jnp.sin(w), jnp.zeros_like(times)[:, None]], axis=1)
    return camera.Pose(pos + jnp.einsum("nij,nj->ni", rot, off), rot)


def init_sensor(env: Env, key, k_tremor, cam_pos, cam_mat) -> dvs.DVSState:
    """DVS state looking at the first pose of the settle step."""
    p = poses(env, cam_pos, cam_mat, k_tremor, jnp.float32(0.0))
    return dvs.init(key, env.dvs_params, camera.render(env.board, env.cam, camera.Pose(p.pos[0], p.rot[0])))


def think(env: Env, net_state, dvs_state, key, k_tremor, t, cam_pos, cam_mat, user, contact, done):
    """One trial's sense + pipeline step (pure; vmap over trials). Finished trials (done) freeze.

    Returns: net state, DVS state, actor spikes int32[5], packed spikes uint8[nbytes] of `env.pops`.
    """
    net = env.pipe.net
    d2, _, events = event_camera.frame_bin(env.board, env.cam, env.dvs_params, dvs_state, key,
                                           poses(env, cam_pos, cam_mat, k_tremor, t), kernel=env.kernel,
                                           unroll=env.rig.dvs.unroll)
    inputs = {"events": events, "user": user, "contact": jnp.reshape(contact, (1,))}
    n2, _ = net.step(net.params, net_state, inputs)
    keep = lambda old, new: jax.tree.map(lambda a, b: jnp.where(done, a, b), old, new)  # noqa: E731
    n2, d2 = keep(net_state, n2), keep(dvs_state, d2)
    actor = n2.spikes["actor"].reshape(-1).astype(jnp.int32) * ~done
    return n2, d2, actor, pack_spikes({k: n2.spikes[k] & ~done for k in env.pops}, env.pops)


def _no_out(env: Env) -> StepOut:
    nbytes = (sum(env.sizes) + 7) // 8
    return StepOut(jnp.zeros(nbytes, jnp.uint8), jnp.full(3, jnp.nan, jnp.float32), jnp.zeros((), bool),
                   jnp.full((), -1, jnp.int32), jnp.zeros((), bool), jnp.zeros((), bool),
                   jnp.zeros((), jnp.float32), jnp.zeros((), bool))


def _no_search(env: Env) -> Search:
    k = env.arm.spec.insertion.n_points if env.search_steps else 1
    return Search(jnp.zeros((), bool), jnp.zeros((), jnp.int32), jnp.zeros(2, jnp.float32), jnp.zeros((k, 2), jnp.float32))


def reset(env: Env, key, user) -> EnvState:
    """A trial from its key and one-hot target: arm reset, settle step, sensor init (MJX physics)."""
    arm = env.arm
    k_reset, k_init, k_bins, k_vib, k_trem = jax.random.split(key, 5)
    s = rarm.reset(arm, k_reset)
    s, o = rarm.step_mjx(arm, s, jnp.zeros(5, jnp.int32), vibration(env, k_vib, 0))
    sensor = init_sensor(env, k_init, k_trem, o.cam_pos, o.cam_mat)
    out = _no_out(env)
    out = out._replace(tip=jnp.asarray(o.tip_pos, out.tip.dtype))
    return EnvState(s, o.cam_pos, o.cam_mat, o.contact, env.pipe.net.state, sensor, o.bad,
                    jnp.stack([k_bins, k_vib, k_trem]), user, jnp.zeros((), jnp.int32), out, _no_search(env))


def searching_from(env: Env, state: EnvState, arm_state: rarm.ArmState, obs: rarm.ArmObs, key) -> EnvState:
    """`state` put in its search phase from a landing: the arm's state and contact observation of a native
    landing (`insertion_phase.descend_to_contact`), the search points drawn from `key`. Tests and
    benchmarks start MJX searches from known impact points this way."""
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    tip = f32(obs.tip_pos)
    points = ins.search_init(env.arm.spec.insertion, tip, key).points
    arm = jax.tree.map(lambda a, b: jnp.asarray(a, jnp.asarray(b).dtype), arm_state, state.arm)
    return state._replace(arm=arm, contact=jnp.asarray(True), out=state.out._replace(tip=tip, push=f32(obs.push_max)),
                          search=Search(jnp.asarray(True), state.t, tip[:2], points))


def step(env: Env, state: EnvState) -> EnvState:
    """One control step of one trial (pure; MJX physics). A finished trial keeps its state."""
    k_bins, k_vib, k_trem = state.keys
    t = state.t + 1
    sr = state.search
    ns, sens, actor, packed = think(env, state.net, state.sensor, jax.random.fold_in(k_bins, t), k_trem,
                                    t.astype(jnp.float32), state.cam_pos, state.cam_mat, state.user,
                                    state.contact, state.done | sr.on)
    arm, forces = env.arm, vibration(env, k_vib, t)
    command = rarm.actor_command(arm, state.arm, actor)
    searching = jnp.zeros((), bool)
    if env.search_steps:
        # the search's step k = t - t0 - 1 starts from the previous step's tip and push (the native loop's order)
        cfg = arm.spec.insertion
        hole = jnp.asarray(arm.spec.holes)[jnp.argmax(state.user)]
        k = t - sr.t0 - 1
        finish = sr.on & (ins.inserted(cfg, hole, state.out.tip) | (k >= env.search_steps))
        searching = sr.on & ~finish
        v = search_velocity(env, state, k)
        command = jax.tree.map(lambda a, b: jnp.where(searching, a, b),
                               rarm.velocity_command(arm, state.arm, v), command)
        if not cfg.vibrate:
            forces = jnp.where(searching, 0.0, forces)
        over = state.done | finish
    else:
        over = state.done
    s2, o = rarm.step_mjx_command(arm, state.arm, command, forces)
    keep = lambda a, b: jax.tree.map(lambda x, y: jnp.where(over, x, y), a, b)  # noqa: E731
    servo = ~over & ~sr.on
    first = o.contact & servo
    out = StepOut(packed, o.tip_pos, first, jnp.where(first, o.socket, -1), o.bad & ~over, servo,
                  jnp.asarray(o.push_max, jnp.float32), searching)
    search = sr
    if env.search_steps:
        start = first & ~o.bad
        pts = ins.search_init(env.arm.spec.insertion, o.tip_pos[:2], jax.random.fold_in(k_bins, 0)).points
        search = Search(searching & ~o.bad | start, jnp.where(start, t, sr.t0),
                        jnp.where(start, o.tip_pos[:2], sr.centre), jnp.where(start, pts, sr.points))
        ended = (sr.on & ~search.on) | (o.bad & ~over)
        timeout = servo & ~search.on & (t >= env.steps)
        done = over | ended | timeout
    else:
        done = over | o.contact | o.bad
    return state._replace(arm=keep(state.arm, s2), cam_pos=keep(state.cam_pos, o.cam_pos),
                          cam_mat=keep(state.cam_mat, o.cam_mat),
                          contact=jnp.where(over, state.contact, o.contact), net=ns, sensor=sens,
                          done=done, t=t, out=out, search=search)


def search_velocity(env: Env, state: EnvState, k):
    """The insertion policy's tip velocity (m/s) at search step k from the previous step's tip and push."""
    cfg, dt = env.arm.spec.insertion, env.arm.spec.control_dt
    sr, tip, push, x_des = state.search, state.out.tip, state.out.push, state.arm.x_des
    if env.actor is None:
        s = ins.SearchState(sr.centre, sr.points, ins.search_period(cfg))
        return ins.search_action(cfg, s, tip, push, x_des, k.astype(jnp.float32) * dt, dt)
    from neurojax.paper import insertion_actor
    dxy = (x_des[:2] - sr.centre) * 1e3
    v = insertion_actor.velocity(env.actor_cfg, *env.actor, dxy, push, jnp.argmax(state.user))
    return ins.reflexes(cfg, v.astype(tip.dtype), tip, push, x_des, dt)
