"""Actor spikes -> end-effector velocity -> joint servo commands; vibration; contact signal.

Pure functions over arrays. Each works on numpy arrays (native backend, no JAX dispatch in the
physics loop) and on jax arrays (MJX backend, jit/vmap-able): the array module is picked from the
inputs. Paper: "Visual Servoing" (actor [-z, -y, +y, +x, -x] -> end-effector translation),
"Insertion" (translation only, orientation fixed), "Simulated Robot" (random xy forces on the end
effector for vibration; trial success = contact with the socket perimeter), EB2 CoS (contact).
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.config import choices, rng

ACTOR_ORDER: tuple[str, ...] = ("-z", "-y", "+y", "+x", "-x")


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Gains and limits of the spike -> velocity -> torque chain (SI units)."""
    window: int = dataclasses.field(default=5, metadata=rng(1, 1000))  # control steps of spike counts
    # end-effector speed (m/s) when a direction neuron spikes every control step of the window
    speed_xy: float = dataclasses.field(default=0.01, metadata=rng(0.0, 1.0))
    speed_z: float = dataclasses.field(default=0.005, metadata=rng(0.0, 1.0))
    # task-space position / orientation error feedback (1/s) inside the DLS inverse kinematics
    k_pos: float = dataclasses.field(default=20.0, metadata=rng(0.0, 1000.0))
    k_rot: float = dataclasses.field(default=20.0, metadata=rng(0.0, 1000.0))
    dls_damping: float = dataclasses.field(default=0.01, metadata=rng(0.0, 10.0))  # lambda (m)
    # joint servo stiffness (N m / rad) and damping (N m s / rad), joints 1..7 (joint 3 is locked)
    kp: tuple[float, ...] = dataclasses.field(
        default=(2000.0, 2000.0, 2000.0, 1500.0, 500.0, 300.0, 100.0), metadata=rng(0.0, 1e6))
    kv: tuple[float, ...] = dataclasses.field(
        default=(60.0, 60.0, 60.0, 40.0, 15.0, 8.0, 3.0), metadata=rng(0.0, 1e5))
    gravity_comp: bool = True
    # target workspace: the end-effector target is kept in this box around the board centre (m)
    workspace_half_xy: float = dataclasses.field(default=0.15, metadata=rng(0.0, 2.0))
    target_z_min: float = dataclasses.field(default=-0.003, metadata=rng(-0.1, 1.0))  # tip target floor
    # vibration forces on the camera mount (docs/robot.md, "Vibration"): "white" = i.i.d. gaussian,
    # std (N) along world x and y, redrawn every substep (the arm is ~3.5x stiffer along y at home,
    # hence the unequal stds); "vibrator" = the paper's ~100 Hz bullet vibrator, a rotating-mass
    # force of `vibrator_force` N (x, y amplitude) turning in the xy plane at `vibrator_hz`, with a
    # random phase per trial
    vibration: str = dataclasses.field(default="white", metadata=choices("white", "vibrator"))
    vibration_std: tuple[float, float] = dataclasses.field(default=(1.5, 4.0), metadata=rng(0.0, 1000.0))
    vibrator_hz: float = dataclasses.field(default=100.0, metadata=rng(0.0, 250.0))
    vibrator_force: tuple[float, float] = dataclasses.field(default=(165.0, 165.0), metadata=rng(0.0, 1e4))
    # EB2 CoS contact: |F_z| at the FT sensor above its free-space baseline, N
    contact_force: float = dataclasses.field(default=1.0, metadata=rng(0.0, 1000.0))
    # the strict success rule of trial records: plug centre within this distance (m) of the target's centre
    success_radius: float = dataclasses.field(default=0.004, metadata=rng(0.0, 1.0))


def _xp(*arrays):
    return jnp if any(isinstance(a, jax.Array) for a in arrays) else np


def push_counts(buf, counts):
    """Append this control step's actor spike counts to the window (oldest dropped).

    Args: buf: int32[window, 5]; counts: int[5] in ACTOR_ORDER. Returns int32[window, 5].
    """
    xp = _xp(buf, counts)
    return xp.concatenate([buf[1:], xp.asarray(counts, dtype=buf.dtype)[None]], axis=0)


def velocity_command(cfg: ControllerConfig, buf):
    """End-effector velocity command (m/s, world frame) from the actor spike-count window.

    Each neuron's rate is its spike count summed over the window divided by the window length,
    clipped to [0, 1] (i.e. at most one spike per control step counts). Then
    v = (speed_xy*(r[+x]-r[-x]), speed_xy*(r[+y]-r[-y]), -speed_z*r[-z]).
    Args: buf: int32[window, 5] in ACTOR_ORDER [-z, -y, +y, +x, -x]. Returns f[3].
    """
    xp = _xp(buf)
    r = xp.clip(buf.sum(axis=0) / buf.shape[0], 0.0, 1.0)
    return xp.stack([cfg.speed_xy * (r[3] - r[4]), cfg.speed_xy * (r[2] - r[1]), -cfg.speed_z * r[0]])


def integrate_target(cfg: ControllerConfig, x_des, v, dt: float, centre):
    """Advance the tip target by v*dt and keep it inside the workspace box. Returns f[3]."""
    xp = _xp(x_des, v)
    x = x_des + v * dt
    lo = xp.stack([centre[0] - cfg.workspace_half_xy, centre[1] - cfg.workspace_half_xy,
                   xp.asarray(cfg.target_z_min, dtype=x.dtype)])
    hi = xp.stack([centre[0] + cfg.workspace_half_xy, centre[1] + cfg.workspace_half_xy,
                   xp.asarray(np.inf, dtype=x.dtype)])
    return xp.clip(x, lo, hi)


def rotation_error(R, R_des):
    """Small-angle rotation vector (rad, world) taking R to R_des: 0.5 * sum_i R[:,i] x R_des[:,i]."""
    xp = _xp(R, R_des)
    return 0.5 * xp.cross(R.T, R_des.T).sum(axis=0)


def dls_reference(cfg: ControllerConfig, q, jacp, jacr, x, R, x_des, R_des, v, dt: float, locked: int):
    """Joint reference from damped-least-squares IK, translation tracked, orientation held.

    Solves dq = J^T (J J^T + lambda^2 I)^-1 e with e = [v*dt + k_pos*dt*(x_prev_des - x),
    k_rot*dt*rot_err] over the joints other than `locked`, whose column is zeroed (joint 3 held
    fixed); q_ref = q + dq and qd_ref = the same DLS map of v.
    Args: q: f[7]; jacp, jacr: f[3, 7] tip Jacobians; x: f[3] tip position; R, R_des: f[3, 3];
    x_des: f[3] target (already advanced by v*dt); v: f[3] commanded velocity; dt: control period.
    Returns: q_ref f[7] (the target at the end of the step), qd_ref f[7] (feed-forward velocity).
    """
    xp = _xp(q, jacp, x)
    mask = xp.ones(q.shape[0], dtype=q.dtype)
    mask = mask.at[locked].set(0.0) if xp is jnp else np.where(np.arange(q.shape[0]) == locked, 0.0, 1.0)
    J = xp.concatenate([jacp, jacr], axis=0) * mask[None, :]
    gain_p = min(cfg.k_pos * dt, 1.0)
    gain_r = min(cfg.k_rot * dt, 1.0)
    e = xp.concatenate([v * dt + gain_p * (x_des - v * dt - x), gain_r * rotation_error(R, R_des)])
    A = J @ J.T + (cfg.dls_damping ** 2) * xp.eye(6, dtype=J.dtype)
    dq = J.T @ xp.linalg.solve(A, e)
    qd = J.T @ xp.linalg.solve(A, xp.concatenate([v, xp.zeros(3, dtype=v.dtype)]))
    return q + dq, qd


def servo_ctrl(kp, kv, q_ref, qd_ref, bias, locked: int, q_locked):
    """Actuator `ctrl` for the affine servos tau = kp*ctrl - kp*q - kv*qdot.

    ctrl = q_ref + (kv*qd_ref + bias)/kp, so tau = kp(q_ref-q) + kv(qd_ref-qdot) + bias, where
    `bias` is the gravity (+Coriolis) compensation torque. The locked joint is driven to q_locked.
    """
    xp = _xp(q_ref, bias)
    q_ref = q_ref.at[locked].set(q_locked) if xp is jnp else np.where(np.arange(q_ref.shape[0]) == locked, q_locked, q_ref)
    return q_ref + (kv * qd_ref + bias) / kp


def vibration_forces(cfg: ControllerConfig, key, t, n_sub: int, dt: float):
    """xy forces (N, world) on the camera mount for each physics substep of control step t: f32[n_sub, 3], z = 0.

    `key` is the trial's vibration key (jax PRNG key): "white" draws from `fold_in(key, t)`, the
    "vibrator" takes its phase from `key` and turns at `vibrator_hz` through the substeps' times.
    A numpy Generator instead of a key draws white forces on the host (fast native loops).
    """
    if isinstance(key, np.random.Generator):
        if cfg.vibration != "white":
            raise ValueError(f"controller.vibration = {cfg.vibration!r} needs a jax PRNG key, not a numpy Generator")
        f = np.zeros((n_sub, 3))
        f[:, :2] = key.normal(0.0, 1.0, size=(n_sub, 2)) * np.asarray(cfg.vibration_std)
        return f
    if cfg.vibration == "vibrator":
        phase = 2 * jnp.pi * jax.random.uniform(key)
        sub = jnp.asarray(t, jnp.int32) * n_sub + jnp.arange(n_sub, dtype=jnp.int32)
        cycles = jnp.mod(sub.astype(jnp.float32) * jnp.float32(cfg.vibrator_hz * dt), 1.0)
        w = 2 * jnp.pi * cycles + phase
        xy = jnp.asarray(cfg.vibrator_force, jnp.float32) * jnp.stack([jnp.cos(w), jnp.sin(w)], axis=1)
    else:
        xy = jnp.asarray(cfg.vibration_std) * jax.random.normal(jax.random.fold_in(key, t), (n_sub, 2))
    return jnp.concatenate([xy, jnp.zeros((n_sub, 1), xy.dtype)], axis=1)


def contact_from_ft(force_world, baseline_world, threshold: float):
    """EB2 CoS contact signal: the FT sensor's z force departs from its free-space value.

    Vibration is in the xy-plane, so only the z component is used. Args: force_world: f[..., 3]
    (N); baseline_world: f[3]. Returns bool[...].
    """
    xp = _xp(force_world)
    return xp.abs(force_world[..., 2] - baseline_world[2]) > threshold


def success_half(rects, plug_half_xy, rim: float):
    """f[4, 2] half-extents (m) of where the plug's centre puts its footprint on each socket's perimeter."""
    return rects[:, 2:] / 2 + rim + plug_half_xy[None, :]


def socket_under(rects, tip_xy, plug_half_xy, rim: float):
    """Index (SOCKETS order) of the socket whose perimeter (rim included) the plug footprint overlaps, else -1.

    Args: rects: f[4, 4] rows (cx, cy, sx, sy); tip_xy: f[2]; plug_half_xy: f[2] plug half-size in
    world x, y; rim: rim width (m). Returns int32[].
    """
    xp = _xp(rects, tip_xy)
    half = success_half(rects, plug_half_xy, rim)
    inside = xp.all(xp.abs(tip_xy[None, :] - rects[:, :2]) <= half, axis=1)
    idx = xp.argmax(inside)
    return xp.where(inside.any(), idx, -1).astype(xp.int32)
