"""Loihi 2 LIF / LIFReset / LIFRefractory, bit-exact with Lava's fixed-point (`fixed_pt`) models.

Per step t (Lava counts from 1), with `a` the summed int32 input of all incoming connections:
reset (LIFReset steps) -> u = wrap24(decay(u, du + 1) + (a << 6)) -> v = sat(decay(v, dv) + u + bias)
unless refractory -> spike where v > vth << 6 -> v = 0 where spiked. u is never reset by a spike.
"""
from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array

from neurojax.engine import fixed
from neurojax.engine.neurons.spec import NeuronSpec


class LIFParams(NamedTuple):
    du: Array                 # int32, current decay 0..4095 (Lava applies du + 1)
    dv: Array                 # int32, voltage decay 0..4095
    vth: Array                # int32, threshold mantissa (compared with v as vth << 6)
    bias_mant: Array          # int32, bias mantissa, scalar or [*shape]; a leaf so it can change at run time
    bias_exp: Array           # int32, bias exponent (negative: arithmetic right shift)
    reset_interval: Array     # int32, 0 = never reset
    reset_offset: Array       # int32
    refractory_period: Array  # int32, 0 = no refractory period


class LIFState(NamedTuple):
    u: Array    # int32[*shape], synaptic current
    v: Array    # int32[*shape], membrane voltage (0 after a spike)
    end: Array  # int32[*shape], last step of the refractory period (v frozen while t <= end)


def _leaf(x, shape: tuple[int, ...], dtype) -> Array:
    a = np.asarray(x)
    return jnp.asarray(a.reshape(shape) if a.ndim else a, dtype)


def params(spec: NeuronSpec) -> LIFParams:
    """Integer parameters of a population (validated beforehand by the network builder)."""
    shape = spec.shape
    return LIFParams(*(_leaf(getattr(spec, f), shape, jnp.int32) for f in LIFParams._fields))


def init(spec: NeuronSpec) -> LIFState:
    shape = spec.shape
    u = jnp.broadcast_to(_leaf(spec.u0, shape, jnp.int32), shape)
    v = jnp.broadcast_to(_leaf(spec.v0, shape, jnp.int32), shape)
    return LIFState(u, v, jnp.zeros(shape, jnp.int32))


def is_reset_step(p: LIFParams, t: Array) -> Array:
    """LIFReset: t % interval == offset % interval (never when interval is 0)."""
    k = jnp.maximum(p.reset_interval, 1)
    return (p.reset_interval > 0) & (t % k == p.reset_offset % k)


def step(p: LIFParams, s: LIFState, a: Array, t: Array, resets: str = "param",
         refractory: bool = True) -> tuple[Array, LIFState]:
    """One Loihi 2 step of every neuron. a: int32[*shape] input; t: int32 Lava time step. -> bool[*shape] spikes.

    Static shortcuts where the spec fixes the outcome (same values, fewer operations): `resets`
    "never" (reset_interval 0) or "always" (reset_interval 1: u and v start every step at 0) instead
    of testing the step; `refractory` False (refractory_period 0) leaves out the refractory hold
    and leaves `end` as it was (without a refractory period it is never read).
    """
    u0, v0 = s.u, s.v
    if resets == "always":
        u0, v0 = jnp.zeros_like(u0), jnp.zeros_like(v0)
    elif resets == "param":
        reset = is_reset_step(p, t)
        u0, v0 = jnp.where(reset, 0, u0), jnp.where(reset, 0, v0)
    u = fixed.wrap24(fixed.decay12(u0, p.du + 1) + (a << fixed.STATE_SCALE))
    bias = fixed.shift(p.bias_mant, p.bias_exp)
    v = fixed.saturate(fixed.decay12(v0, p.dv) + u + bias)
    if refractory:
        v = jnp.where(s.end < t, v, v0)
    spiked = v > (p.vth << fixed.STATE_SCALE)
    end = jnp.where(spiked, t + p.refractory_period, s.end) if refractory else s.end
    return spiked, LIFState(u, jnp.where(spiked, 0, v), end)
