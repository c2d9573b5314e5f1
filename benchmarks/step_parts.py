"""The parts of one closed-loop MJX step, each vmapped over trials and jittable on its own, for the
benchmarks that look inside the step (profile_step.py, determinism_parts.py)."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from neurojax.experiments import env as E
from robot import arm as rarm
from robot import event_camera


def sense(env, s):
    """The DVS bin of each trial's last camera poses: (DVS state, event counts, input spikes)."""
    def one(s):
        k_bins, _, k_trem = s.keys
        p = E.poses(env, s.cam_pos, s.cam_mat, k_trem, (s.t + 1).astype(jnp.float32))
        return event_camera.frame_bin(env.board, env.cam, env.dvs_params, s.sensor,
                                      jax.random.fold_in(k_bins, s.t + 1), p, kernel=env.kernel,
                                      unroll=env.rig.dvs.unroll)
    return jax.vmap(one)(s)


def brain(env, s, events):
    """One pipeline step of each trial on its input spikes: the new network state."""
    def one(s, ev):
        inputs = {"events": ev, "user": s.user, "contact": jnp.reshape(s.contact, (1,))}
        return env.pipe.net.step(env.pipe.net.params, s.net, inputs)[0]
    return jax.vmap(one)(s, events)


def body(env, s, actor):
    """One arm control step of each trial driven by actor spikes int32[B, 5]: (arm state, observation)."""
    return jax.vmap(lambda st, c, kv, t: rarm.step_mjx(env.arm, st, c, E.vibration(env, kv, t)))(
        s.arm, actor, s.keys[:, 1], s.t + 1)


def actor_spikes(net):
    """The actor's spikes int32[B, 5] in a batch of network states."""
    return net.spikes["actor"].reshape(-1, 5).astype(jnp.int32)
