"""Physics environment: the iiwa peg arm over the socketboard, one interface, two backends.

`make_arm(cfg, rig) -> Arm` (host side, raises on bad config; the board and camera come from the rig's
scene, robot/mjcf.py arm_board and arm_camera), `reset(arm, key) -> ArmState`,
`step(arm, state, actor_counts, key) -> (ArmState, ArmObs)`: one control step (n_substeps physics
substeps, 20 ms by default). Backend "native": C MuJoCo on one scratch `MjData` per model (states
are plain arrays; loop over trials in Python; not thread-safe). Backend "mjx": pure JAX,
jit/vmap-able (`jax.jit(step)` with `arm` as an argument works: its model-specific parts are
static or pytree leaves). Both use the same XML and the same state layout, so a state made by one
backend steps on the other. Paper sections: "Simulated Robot", "Visual Servoing", "Real Robot".
"""
from __future__ import annotations

import dataclasses
import math
from functools import partial
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from neurojax.engine import config as nconfig
from neurojax.engine.config import choices

from robot import controller as ctl
from robot import mjcf
from robot.camera import MUJOCO_TO_CAMERA, RigConfig, load_rig
from robot.controller import ControllerConfig
from robot.insertion import InsertionConfig
from robot.mjcf import (ArmConfig, BoardConfig, CameraConfig, HomeConfig, PhysicsConfig, ToolConfig,
                   LOCKED_JOINT, N_JOINTS)

VEL_LIMIT = 1e3  # rad/s: faster than this counts as unstable physics (`bad`)


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """configs/robot.toml: the whole robot side of a trial."""
    backend: str = dataclasses.field(default="native", metadata=choices("native", "mjx"))
    arm: ArmConfig = dataclasses.field(default_factory=ArmConfig)
    tool: ToolConfig = dataclasses.field(default_factory=ToolConfig)
    home: HomeConfig = dataclasses.field(default_factory=HomeConfig)
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    insertion: InsertionConfig = dataclasses.field(default_factory=InsertionConfig)


def load_config(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> RobotConfig:
    """Load configs/robot.toml (or `path`) with dotted `key=value` overrides."""
    return nconfig.load(path or nconfig.config_dir() / "robot.toml", RobotConfig, overrides)


@dataclasses.dataclass(frozen=True)
class ArmSpec:
    """What shapes the program (static under jit)."""
    backend: str
    n_substeps: int
    timestep: float      # s, physics
    control_dt: float    # s, = n_substeps * timestep
    window: int          # actor spike-count window, control steps
    nq: int
    nv: int
    tip_site: int
    cam_site: int
    ft_site: int
    tip_body: int
    cam_body: int
    ft_adr: int          # sensordata address of the 3 force components (torque follows)
    q_locked: float      # rad, joint 3
    rim: float           # m, socket rim width
    plug_half_xy: tuple[float, float]  # m, plug half-size along world x, y
    ctrl: ControllerConfig
    insertion: InsertionConfig = InsertionConfig()
    holes: tuple[tuple[float, float, float, float], ...] = ()  # (cx, cy, sx, sy) m per socket, if enabled


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Arm:
    """A built arm: spec + models + arrays needed by `reset`/`step`."""
    spec: ArmSpec = dataclasses.field(metadata=dict(static=True))
    mj_model: mujoco.MjModel = dataclasses.field(metadata=dict(static=True))
    mjx_model: object          # mjx.Model for backend "mjx", else None
    home_q: jax.Array          # f[7] rad
    R_des: jax.Array           # f[3, 3] tip orientation held by the controller (home)
    ft_baseline: jax.Array     # f[3] N, world-frame FT force in free space at home
    board_centre: jax.Array    # f[2] m
    socket_rects: jax.Array    # f[4, 4] (cx, cy, sx, sy) in SOCKETS order
    kp: jax.Array              # f[7]
    kv: jax.Array              # f[7]
    q_noise: jax.Array         # f[7] rad, reset noise std (0 for joint 3)
    xml: str = dataclasses.field(default="", metadata=dict(static=True))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ArmState:
    """Per-trial state (numpy arrays on the native backend, jax arrays on MJX)."""
    qpos: jax.Array            # f[7] rad
    qvel: jax.Array            # f[7] rad/s
    qacc_warmstart: jax.Array  # f[7] solver warm start
    time: jax.Array            # f[] s
    x_des: jax.Array           # f[3] m, tip target (world)
    counts: jax.Array          # int32[window, 5] actor spike counts, oldest first
    contact: jax.Array         # bool[] latched: the peg has touched the board (EB2 CoS)
    bad: jax.Array             # bool[] latched: physics went NaN/unstable; the trial is over


class ArmObs(NamedTuple):
    """What one control step reports."""
    cam_pos: jax.Array         # f[n_sub, 3] camera (lens) position, world, at each substep start
    cam_mat: jax.Array         # f[n_sub, 3, 3] camera rotation, robot/camera.py `Pose.rot` convention:
                               # columns = image right, image down, optical axis (world coords)
    tip_pos: jax.Array         # f[3] plug tip, world, at the last substep
    ft_force: jax.Array        # f[3] N, FT force in world frame minus the free-space baseline (last substep)
    contact: jax.Array         # bool[] contact detected during this step (FT z force above threshold)
    socket: jax.Array          # int32[] socket (SOCKETS order) under the plug if contact, else -1
    bad: jax.Array             # bool[] physics unstable (latched)
    push_max: jax.Array        # f[] N, largest downward push (-z FT force change) over the step's substeps


# ---------------------------------------------------------------------------------------- build
def _id(m: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(m, kind, name)
    if i < 0:
        raise ValueError(f"model has no {kind.name} named {name!r}")
    return i


def _compile(cfg: RobotConfig, cam: CameraConfig, board: BoardConfig) -> tuple[str, mujoco.MjModel]:
    c = cfg.controller
    for name, v in (("controller.kp", c.kp), ("controller.kv", c.kv)):
        if len(v) != N_JOINTS:
            raise ValueError(f"{name} must have {N_JOINTS} values, got {len(v)}")
    if min(c.kp) <= 0:
        raise ValueError(f"controller.kp must be > 0 for every joint, got {c.kp}")
    xml = mjcf.build_xml(cfg.arm, cfg.tool, cam, board, cfg.physics, c.kp, c.kv, cfg.insertion)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as err:
        raise ValueError(f"the generated MJCF does not compile: {err}") from None
    return xml, model


def _ik(m: mujoco.MjModel, d: mujoco.MjData, site: int, pos: np.ndarray, R: np.ndarray, q0: np.ndarray,
        locked: int, iters: int = 300) -> np.ndarray:
    """Damped-least-squares IK of a site pose over all joints but `locked` (host side)."""
    q = q0.copy()
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    for _ in range(iters):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jp, jr, site)
        e = np.concatenate([pos - d.site_xpos[site], ctl.rotation_error(d.site_xmat[site].reshape(3, 3), R)])
        if np.abs(e).max() < 1e-10:
            break
        J = np.concatenate([jp, jr])
        J[:, locked] = 0
        q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e), lo, hi)
    return q


def solve_home_q(cfg: RobotConfig, model: mujoco.MjModel, cam: CameraConfig, board: BoardConfig) -> np.ndarray:
    """Home joint angles (rad): camera looking straight down from `cam.home_height`.

    home.aim = "camera": the optical axis passes through the board centre (the board fills the
    view); "peg": the peg axis passes through the board centre. Joint 3 sits at its locked value.
    Raises ValueError if the pose is not reachable within 0.1 mm.
    """
    d = mujoco.MjData(model)
    site = _id(model, mujoco.mjtObj.mjOBJ_SITE, "camera")
    h = cam.home_height
    off = mjcf.camera_offset(cfg.tool, cam)
    cx, cy = board.centre
    target = np.array([cx, cy + (off if cfg.home.aim == "peg" else 0.0), h])
    q0 = np.radians([0.0, 45.0, cfg.arm.locked_joint_deg, -90.0, 0.0, 45.0, 0.0])
    q = _ik(model, d, site, target, np.eye(3), q0, LOCKED_JOINT)
    d.qpos[:] = q
    mujoco.mj_kinematics(model, d)
    err = np.linalg.norm(d.site_xpos[site] - target)
    if err > 1e-4:
        raise ValueError(f"home pose unreachable: camera target {target} missed by {err:.4f} m "
                         f"(arm.base_pos = {cfg.arm.base_pos}, camera.home_height = {h:.3f})")
    return q


def make_arm(cfg: RobotConfig, rig: RigConfig | None = None) -> Arm:
    """Build the model for `cfg.backend` over the board of `rig` (default configs/scene.toml), solve the
    home pose and look up ids. Raises ValueError."""
    rig = rig or load_rig()
    view, board = mjcf.arm_camera(rig), mjcf.arm_board(rig.scene)
    mjcf.check_config(cfg.arm, cfg.tool, view, board, cfg.home)
    xml, m = _compile(cfg, view, board)
    d = mujoco.MjData(m)
    obj = mujoco.mjtObj
    tip = _id(m, obj.mjOBJ_SITE, "tip")
    cam = _id(m, obj.mjOBJ_SITE, "camera")
    ft = _id(m, obj.mjOBJ_SITE, "ft")
    ft_adr = int(m.sensor_adr[_id(m, obj.mjOBJ_SENSOR, "ft_force")])
    q_home = np.radians(cfg.home.q_deg) if cfg.home.q_deg else solve_home_q(cfg, m, view, board)
    q_locked = math.radians(cfg.arm.locked_joint_deg)
    if abs(q_home[LOCKED_JOINT] - q_locked) > 1e-9:
        raise ValueError(f"home.q_deg[2] must equal arm.locked_joint_deg = {cfg.arm.locked_joint_deg}")
    c = cfg.controller
    kp, kv = np.array(c.kp, float), np.array(c.kv, float)
    # free-space FT baseline at home: hold the pose with gravity compensation, qacc ~ 0
    d.qpos[:] = q_home
    mujoco.mj_forward(m, d)
    d.ctrl[:] = ctl.servo_ctrl(kp, kv, q_home, np.zeros(7), d.qfrc_bias.copy(), LOCKED_JOINT, q_locked)
    mujoco.mj_forward(m, d)
    R_ft = d.site_xmat[ft].reshape(3, 3)
    ft_base = R_ft @ d.sensordata[ft_adr:ft_adr + 3]
    R_des = d.site_xmat[tip].reshape(3, 3).copy()
    # the plug box: body-frame x half = plug_size[1]/2, y half = plug_size[0]/2; map to world at home
    half_body = np.array([cfg.tool.plug_size[1] / 2, cfg.tool.plug_size[0] / 2, 0.0])
    half_world = np.abs(R_des) @ half_body
    spec = ArmSpec(
        backend=cfg.backend, n_substeps=cfg.physics.n_substeps, timestep=cfg.physics.timestep,
        control_dt=cfg.physics.n_substeps * cfg.physics.timestep, window=c.window, nq=m.nq, nv=m.nv,
        tip_site=tip, cam_site=cam, ft_site=ft, tip_body=int(m.site_bodyid[tip]),
        cam_body=int(m.site_bodyid[cam]), ft_adr=ft_adr, q_locked=q_locked, rim=board.rim_width,
        plug_half_xy=(float(half_world[0]), float(half_world[1])), ctrl=c, insertion=cfg.insertion,
        holes=tuple(tuple(map(float, h)) for h in mjcf.board_holes(board, cfg.tool, cfg.insertion))
        if cfg.insertion.enabled else ())
    mjx_model = None
    if cfg.backend == "mjx":
        from mujoco import mjx
        try:
            mjx_model = mjx.put_model(m)
        except NotImplementedError as err:
            raise ValueError(f"the model uses a feature MJX lacks: {err}") from None
    noise = np.full(7, math.radians(cfg.home.q_noise_deg))
    noise[LOCKED_JOINT] = 0.0
    return Arm(spec=spec, mj_model=m, mjx_model=mjx_model, home_q=q_home, R_des=R_des,
               ft_baseline=ft_base, board_centre=np.array(board.centre, float),
               socket_rects=mjcf.socket_rects(board), kp=kp, kv=kv, q_noise=noise, xml=xml)


# ------------------------------------------------------------------------------------ kinematics
class Kinematics(NamedTuple):
    """Site poses (world) for one joint vector."""
    flange_pos: np.ndarray   # f[3]
    flange_mat: np.ndarray   # f[3, 3]
    tip_pos: np.ndarray      # f[3]
    tip_mat: np.ndarray      # f[3, 3]
    cam_pos: np.ndarray      # f[3]
    cam_mat: np.ndarray      # f[3, 3] camera rotation, robot/camera.py `Pose.rot` convention


def forward_kinematics(arm: Arm, q) -> Kinematics:
    """Flange, plug-tip and camera poses (world frame, m) at joint angles q (rad, f[7]); host side."""
    m = arm.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(q, float)
    mujoco.mj_kinematics(m, d)
    fl = _id(m, mujoco.mjtObj.mjOBJ_SITE, "flange")
    s = arm.spec
    g = lambda i: (d.site_xpos[i].copy(), d.site_xmat[i].reshape(3, 3).copy())  # noqa: E731
    cam_pos, cam_mat = g(s.cam_site)
    return Kinematics(*g(fl), *g(s.tip_site), cam_pos, cam_mat * MUJOCO_TO_CAMERA)


# ------------------------------------------------------------------------------------ reset/step
def _tip_mjx(m, q, site: int):
    """The tip site's position at joint angles q (MJX kinematics). Under vmap `reset` maps it one trial at
    a time: vmapped over q with the model an argument of the program (as `neurojax trials` passes it),
    XLA:CPU takes ~50x longer to compile it (BENCHMARKS.md "Compile time")."""
    from mujoco import mjx
    return mjx.kinematics(m, mjx.make_data(m).replace(qpos=q)).site_xpos[site]


def reset(arm: Arm, key) -> ArmState:
    """A trial's initial state: home pose plus gaussian joint noise (not joint 3), at rest.

    The tip target starts where the noisy pose puts the tip; the orientation target is the nominal
    home orientation (peg straight down). `key`: jax PRNG key, or numpy Generator (native).
    """
    s = arm.spec
    if s.backend == "mjx":
        q = jnp.asarray(arm.home_q) + jnp.asarray(arm.q_noise) * jax.random.normal(key, (s.nq,))
        x = jax.custom_batching.sequential_vmap(partial(_tip_mjx, site=s.tip_site))(arm.mjx_model, q)
        z = jnp.zeros(s.nv)
        return ArmState(q, z, z, jnp.zeros(()), x, jnp.zeros((s.window, 5), jnp.int32),
                        jnp.zeros((), bool), jnp.zeros((), bool))
    noise = key.normal(size=s.nq) if isinstance(key, np.random.Generator) else np.asarray(jax.random.normal(key, (s.nq,)))
    q = np.asarray(arm.home_q) + np.asarray(arm.q_noise) * noise
    x = forward_kinematics(arm, q).tip_pos
    z = np.zeros(s.nv)
    return ArmState(q, z, z.copy(), np.zeros(()), x, np.zeros((s.window, 5), np.int32),
                    np.zeros((), bool), np.zeros((), bool))


def step(arm: Arm, state: ArmState, actor_counts, key, t=0) -> tuple[ArmState, ArmObs]:
    """Advance one control step: actor spike counts -> velocity -> servo ctrl -> n_substeps physics.

    Args: actor_counts: int[5] spikes of the actor neurons [-z, -y, +y, +x, -x] in this control
    step; key: the trial's jax PRNG key of the vibration forces (or a numpy Generator: white forces
    drawn on the host, native only); t: the control step's index.
    Returns: new state and the observation. A trial whose physics went bad stays frozen with
    `bad` set; it never raises.
    """
    forces = ctl.vibration_forces(arm.spec.ctrl, key, t, arm.spec.n_substeps, arm.spec.timestep)
    if arm.spec.backend == "mjx":
        return step_mjx(arm, state, jnp.asarray(actor_counts, jnp.int32), forces)
    return step_native(arm, state, np.asarray(actor_counts, np.int32), np.asarray(forces, float))


def _floored(s: ArmSpec) -> ctl.ControllerConfig:
    """The controller whose tip target may go down to the hole floors (`insertion.depth`) when the board has
    holes: a plug that enters a hole without touching its walls descends to the floor and touches there."""
    return dataclasses.replace(s.ctrl, target_z_min=-s.insertion.depth) if s.insertion.enabled else s.ctrl


def actor_command(arm: Arm, state: ArmState, counts):
    """The actor's command: (velocity f[3], advanced tip target f[3], counts buffer)."""
    s = arm.spec
    buf = ctl.push_counts(state.counts, counts)
    v = ctl.velocity_command(s.ctrl, buf)
    return v, ctl.integrate_target(_floored(s), state.x_des, v, s.control_dt, arm.board_centre), buf


def velocity_command(arm: Arm, state: ArmState, v):
    """A direct tip velocity (m/s) as the command (the insertion search; the target may go down to the floors)."""
    s = arm.spec
    return v, ctl.integrate_target(_floored(s), state.x_des, v, s.control_dt, arm.board_centre), state.counts


def _control(arm: Arm, state: ArmState, command, q, x, R, jacp, jacr, bias):
    """Shared control law for a command (v, x_des, buf): returns (ctrl f[7], x_des f[3], counts buffer)."""
    s = arm.spec
    v, x_des, buf = command
    q_ref, qd_ref = ctl.dls_reference(s.ctrl, q, jacp, jacr, x, R, x_des, arm.R_des, v, s.control_dt, LOCKED_JOINT)
    bias = bias if s.ctrl.gravity_comp else bias * 0
    ctrl = ctl.servo_ctrl(arm.kp, arm.kv, q_ref, qd_ref, bias, LOCKED_JOINT, s.q_locked)
    return ctrl, x_des, buf


def _vibration_stops_at_touch(s: ArmSpec) -> bool:
    """With the insertion on and `insertion.vibrate` off, the camera's vibration forces stop after the first
    substep whose FT reading is a contact: the rest of the contact step is not shaken."""
    return bool(s.insertion.enabled and not s.insertion.vibrate)


def _bad_obs(arm: Arm, state: ArmState) -> ArmObs:
    n = arm.spec.n_substeps
    nan = np.full(3, np.nan)
    return ArmObs(np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan), nan, nan.copy(),
                  np.zeros((), bool), np.array(-1, np.int32), np.ones((), bool), np.array(np.nan))


_SCRATCH: dict[int, tuple[mujoco.MjModel, mujoco.MjData]] = {}


def _scratch(m: mujoco.MjModel) -> mujoco.MjData:
    """The native backend's reusable MjData of model `m`; every step first writes the state it reads."""
    hit = _SCRATCH.get(id(m))
    if hit is None or hit[0] is not m:
        hit = _SCRATCH[id(m)] = (m, mujoco.MjData(m))
    return hit[1]


def step_native(arm: Arm, state: ArmState, counts: np.ndarray, forces: np.ndarray) -> tuple[ArmState, ArmObs]:
    """C MuJoCo control step with explicit vibration forces f[n_sub, 3] (see `step`)."""
    return _step_native(arm, state, lambda: actor_command(arm, state, counts), forces)


def step_native_velocity(arm: Arm, state: ArmState, v: np.ndarray, forces: np.ndarray) -> tuple[ArmState, ArmObs]:
    """C MuJoCo control step driven by a tip velocity v f[3] (m/s, world) instead of actor spikes.

    The insertion search's step: the target's z floor is the hole floor (`insertion.depth`), not
    `controller.target_z_min`; the spike window is left as it was.
    """
    return _step_native(arm, state, lambda: velocity_command(arm, state, np.asarray(v, float)), forces)


def _step_native(arm: Arm, state: ArmState, command, forces: np.ndarray) -> tuple[ArmState, ArmObs]:
    """One C MuJoCo control step; `command()` gives (v, x_des, counts buffer)."""
    s, m = arm.spec, arm.mj_model
    d = _scratch(m)
    if bool(state.bad):
        return state, _bad_obs(arm, state)
    n = s.n_substeps
    warn0 = [d.warning[i].number for i in range(len(d.warning))]
    d.qpos[:] = state.qpos
    d.qvel[:] = state.qvel
    d.qacc_warmstart[:] = state.qacc_warmstart
    d.time = float(state.time)
    d.xfrc_applied[:] = 0.0
    d.qfrc_applied[:] = 0.0
    cam_pos, cam_mat = np.empty((n, 3)), np.empty((n, 3, 3))
    ft = np.empty((n, 3))
    ok = bool(np.isfinite(state.qpos).all() and np.isfinite(state.qvel).all())
    if ok:
        mujoco.mj_forward(m, d)
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, s.tip_site)
        ctrl, x_des, buf = _control(arm, state, command(), d.qpos.copy(), d.site_xpos[s.tip_site].copy(),
                                    d.site_xmat[s.tip_site].reshape(3, 3).copy(), jacp, jacr, d.qfrc_bias.copy())
        ok = bool(np.isfinite(ctrl).all())
    if ok:
        d.ctrl[:] = ctrl
        cut, touched = _vibration_stops_at_touch(s), False
        for k in range(n):
            d.xfrc_applied[s.cam_body, :3] = 0.0 if touched else forces[k]
            mujoco.mj_step(m, d)
            cam_pos[k] = d.site_xpos[s.cam_site]
            cam_mat[k] = d.site_xmat[s.cam_site].reshape(3, 3) * MUJOCO_TO_CAMERA
            ft[k] = d.site_xmat[s.ft_site].reshape(3, 3) @ d.sensordata[s.ft_adr:s.ft_adr + 3]
            touched = cut and (touched or bool(ctl.contact_from_ft(ft[k], arm.ft_baseline, s.ctrl.contact_force)))
        warned = any(d.warning[i].number > warn0[i] for i in range(len(d.warning)))
        ok = (not warned and np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
              and np.abs(d.qvel).max() < VEL_LIMIT)
    if not ok:
        bad_state = dataclasses.replace(state, bad=np.ones((), bool))
        return bad_state, _bad_obs(arm, bad_state)
    ft_rel = ft - arm.ft_baseline
    touch = ctl.contact_from_ft(ft, arm.ft_baseline, s.ctrl.contact_force)
    contact = bool(touch.any())
    tip = d.site_xpos[s.tip_site].copy()
    sock = ctl.socket_under(arm.socket_rects, tip[:2], np.array(s.plug_half_xy), s.rim) if contact else np.int32(-1)
    new = ArmState(d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), np.array(d.time), x_des, buf,
                   np.array(bool(state.contact) or contact), np.zeros((), bool))
    return new, ArmObs(cam_pos, cam_mat, tip, ft_rel[-1], np.array(contact), np.asarray(sock, np.int32),
                       np.zeros((), bool), np.array(-ft_rel[:, 2].min()))


def step_mjx(arm: Arm, state: ArmState, counts: jax.Array, forces: jax.Array) -> tuple[ArmState, ArmObs]:
    """MJX control step, pure JAX (jit/vmap over `state`, `counts`, `forces`); see `step`."""
    return step_mjx_command(arm, state, actor_command(arm, state, counts), forces)


def step_mjx_velocity(arm: Arm, state: ArmState, v: jax.Array, forces: jax.Array) -> tuple[ArmState, ArmObs]:
    """MJX control step driven by a tip velocity v f[3] (m/s, world): `step_native_velocity` on MJX."""
    return step_mjx_command(arm, state, velocity_command(arm, state, v), forces)


def step_mjx_command(arm: Arm, state: ArmState, command, forces: jax.Array) -> tuple[ArmState, ArmObs]:
    """MJX control step of a command (v, x_des, counts buffer) from `actor_command` or `velocity_command`
    (a trial that switches from the servo to the insertion search selects between the two)."""
    from mujoco import mjx
    s, m = arm.spec, arm.mjx_model
    if m is None:
        raise ValueError("step_mjx needs an Arm built with backend = \"mjx\"")
    qpos = jnp.asarray(state.qpos)
    finite_in = jnp.isfinite(qpos).all() & jnp.isfinite(jnp.asarray(state.qvel)).all()
    clean = lambda a: jnp.where(finite_in, jnp.asarray(a), 0.0)
    d = mjx.make_data(m).replace(qpos=jnp.where(finite_in, qpos, jnp.asarray(arm.home_q)),
                                 qvel=clean(state.qvel), qacc_warmstart=clean(state.qacc_warmstart),
                                 time=jnp.asarray(state.time))
    d = mjx.forward(m, d)
    x = d.site_xpos[s.tip_site]
    jacp, jacr = mjx.jac(m, d, x, s.tip_body)
    ctrl, x_des, buf = _control(arm, state, command, d.qpos, x, d.site_xmat[s.tip_site],
                                jacp.T, jacr.T, d.qfrc_bias)
    d = d.replace(ctrl=ctrl)

    cut = _vibration_stops_at_touch(s)

    def sub(carry, f):
        d, touched = carry
        d = d.replace(xfrc_applied=d.xfrc_applied.at[s.cam_body, :3].set(jnp.where(touched, 0.0, f)))
        d = mjx.step(m, d)
        ftw = d.site_xmat[s.ft_site] @ d.sensordata[s.ft_adr:s.ft_adr + 3]
        touched = touched | (cut & ctl.contact_from_ft(ftw, jnp.asarray(arm.ft_baseline), s.ctrl.contact_force))
        return (d, touched), (d.site_xpos[s.cam_site], d.site_xmat[s.cam_site] * jnp.asarray(MUJOCO_TO_CAMERA), ftw)

    (d, _), (cam_pos, cam_mat, ft) = jax.lax.scan(sub, (d, jnp.zeros((), bool)), forces)
    bad = (jnp.asarray(state.bad) | ~finite_in | ~jnp.isfinite(d.qpos).all() | ~jnp.isfinite(d.qvel).all()
           | (jnp.abs(d.qvel).max() >= VEL_LIMIT) | ~jnp.isfinite(ctrl).all())
    touch = ctl.contact_from_ft(ft, jnp.asarray(arm.ft_baseline), s.ctrl.contact_force).any() & ~bad
    tip = d.site_xpos[s.tip_site]
    sock = jnp.where(touch, ctl.socket_under(jnp.asarray(arm.socket_rects), tip[:2],
                                             jnp.asarray(s.plug_half_xy), s.rim), -1).astype(jnp.int32)
    keep = lambda old, new: jnp.where(bad, jnp.asarray(old), new)
    new = ArmState(keep(state.qpos, d.qpos), keep(state.qvel, d.qvel), keep(state.qacc_warmstart, d.qacc_warmstart),
                   keep(state.time, d.time), keep(state.x_des, x_des), keep(state.counts, buf),
                   jnp.asarray(state.contact) | touch, bad)
    nan = lambda a: jnp.where(bad, jnp.nan, a)
    ft_rel = ft - jnp.asarray(arm.ft_baseline)
    return new, ArmObs(nan(cam_pos), nan(cam_mat), nan(tip), nan(ft_rel[-1]), touch, sock, bad,
                       nan(-ft_rel[:, 2].min()))
