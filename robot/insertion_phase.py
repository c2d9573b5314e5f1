"""The insertion phase on the native backend: after the first contact, `insertion.search_action` drives the arm
until the plug is in the target's hole or the time is up (docs/robot.md "Insertion")."""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from robot import arm as rarm
from robot import insertion as ins


class InsertionResult(NamedTuple):
    """One insertion search."""
    inserted: bool
    time_s: float          # s from the first contact to insertion (NaN if not inserted)
    peak_force_n: float    # N, largest downward push over the search's substeps after its first step
    impact_force_n: float  # N, largest push of the contact step and the first search step (the approach's impact)
    bad: bool              # the physics went bad during the search
    tip: np.ndarray        # f64[T, 3] tip after each control step (m, world)
    push: np.ndarray       # f64[T] N, largest downward push of each control step


Actor = Callable[[np.ndarray, float, int], np.ndarray]  # (target xy offset from impact mm, push N, target) -> v m/s


def run_insertion(arm: rarm.Arm, state: rarm.ArmState, obs: rarm.ArmObs, target: int, seconds: float,
                  rng: np.random.Generator, forces: Callable[[int], np.ndarray],
                  actor: Actor | None = None) -> InsertionResult:
    """Search from the contact step's `state` and `obs` for at most `seconds`; stops once inserted.

    Args: target: socket index (SOCKETS order) whose hole counts; rng: the gaussian search points'
    generator; forces(k): vibration forces f[n_sub, 3] of the k-th search step; actor: a policy in
    place of the classical search (e.g. the spiking actor), given the tip target's xy offset from the
    impact point (mm), the push (N) and the target, run under `insertion.reflexes`. The force limit is
    the search's: the approach's impact (contact step and the first search step, while the servo's
    momentum decays) is reported apart, as `impact_force_n`.
    """
    cfg, dt = arm.spec.insertion, arm.spec.control_dt
    if not cfg.enabled:
        raise ValueError("insertion needs the socket holes: set insertion.enabled = true in the robot config")
    hole = np.asarray(arm.spec.holes[target])
    search = ins.search_init(cfg, obs.tip_pos, rng)
    peak, impact = 0.0, float(obs.push_max)
    tips, pushes = [], []

    def result(inserted: bool, time_s: float, bad: bool) -> InsertionResult:
        return InsertionResult(inserted, time_s, peak, impact, bad, np.array(tips).reshape(-1, 3), np.array(pushes, float))

    for k in range(int(round(seconds / dt))):
        if ins.inserted(cfg, hole, obs.tip_pos):
            return result(True, k * dt, False)
        if actor is None:
            v = ins.search_action(cfg, search, obs.tip_pos, obs.push_max, state.x_des, k * dt, dt)
        else:
            dxy = (np.asarray(state.x_des, float)[:2] - search.centre) * 1e3
            v = ins.reflexes(cfg, actor(dxy, float(obs.push_max), target), obs.tip_pos, obs.push_max, state.x_des, dt)
        state, obs = rarm.step_native_velocity(arm, state, v, forces(k))
        if bool(obs.bad):
            return result(False, float("nan"), True)
        if k == 0:
            impact = max(impact, float(obs.push_max))
        else:
            peak = max(peak, float(obs.push_max))
        tips.append(np.asarray(obs.tip_pos, float).copy())
        pushes.append(float(obs.push_max))
    done = bool(ins.inserted(cfg, hole, obs.tip_pos))
    return result(done, len(tips) * dt if done else float("nan"), False)


def descend_to_contact(arm: rarm.Arm, state: rarm.ArmState, xy, speed: float, max_steps: int,
                       forces: Callable[[int], np.ndarray]) -> tuple[rarm.ArmState, rarm.ArmObs]:
    """Move the tip target to `xy` (world m) and straight down at up to `speed` (m/s) until the first contact.

    Tests and figures start searches from known impact points this way. Returns the contact step's
    state and observation (or the last step's, if no contact came within `max_steps`).
    """
    dt = arm.spec.control_dt
    goal = np.asarray(xy, float)
    obs = None
    for k in range(max_steps):
        d = goal - np.asarray(state.x_des, float)[:2]
        vxy = np.clip(d / dt, -speed, speed)
        vz = -speed if np.hypot(*d) < 1e-4 else 0.0
        state, obs = rarm.step_native_velocity(arm, state, np.array([vxy[0], vxy[1], vz]), forces(k))
        if bool(obs.contact) or bool(obs.bad):
            break
    return state, obs
