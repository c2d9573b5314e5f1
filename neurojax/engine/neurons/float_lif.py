"""Lava's floating-point (`floating_pt`) LIF / LIFReset / LIFRefractory, from the same integer spec.

u = u (1 - du) + a; v = v (1 - dv) + u + bias; spike where v > vth; v = 0 where spiked. Loihi integers
map as du -> (du + 1) / 4096, dv -> dv / 4096, bias -> bias_mant 2^bias_exp / 64, u0, v0 -> / 64, so
the float model is the fixed-point one divided by 2^6 without the per-step rounding.
"""
from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array

from neurojax.engine.neurons.spec import NeuronSpec


class FloatLIFParams(NamedTuple):
    du: Array                 # float, fraction of u lost per step
    dv: Array                 # float, fraction of v lost per step
    vth: Array                # float, threshold
    bias: Array               # float, scalar or [*shape]
    reset_interval: Array     # int32, 0 = never reset
    reset_offset: Array       # int32
    refractory_period: Array  # int32


class FloatLIFState(NamedTuple):
    u: Array    # float[*shape]
    v: Array    # float[*shape]
    end: Array  # int32[*shape], last step of the refractory period


def _leaf(x, shape: tuple[int, ...], dtype) -> Array:
    a = np.asarray(x)
    return jnp.asarray(a.reshape(shape) if a.ndim else a, dtype)


def params(spec: NeuronSpec, dtype=jnp.float32) -> FloatLIFParams:
    """Float parameters mapped from the Loihi integers of `spec`."""
    shape = spec.shape
    mant = np.asarray(spec.bias_mant, np.float64)
    bias = mant * np.exp2(np.asarray(spec.bias_exp, np.float64)) / 64.0
    return FloatLIFParams(
        _leaf((np.asarray(spec.du, np.float64) + 1) / 4096, shape, dtype),
        _leaf(np.asarray(spec.dv, np.float64) / 4096, shape, dtype),
        _leaf(np.asarray(spec.vth, np.float64), shape, dtype),
        _leaf(bias, shape, dtype),
        _leaf(spec.reset_interval, shape, jnp.int32),
        _leaf(spec.reset_offset, shape, jnp.int32),
        _leaf(spec.refractory_period, shape, jnp.int32))


def init(spec: NeuronSpec, dtype=jnp.float32) -> FloatLIFState:
    shape = spec.shape
    u = jnp.broadcast_to(_leaf(np.asarray(spec.u0, np.float64) / 64, shape, dtype), shape)
    v = jnp.broadcast_to(_leaf(np.asarray(spec.v0, np.float64) / 64, shape, dtype), shape)
    return FloatLIFState(u, v, jnp.zeros(shape, jnp.int32))


def step(p: FloatLIFParams, s: FloatLIFState, a: Array, t: Array, resets: str = "param",
         refractory: bool = True) -> tuple[Array, FloatLIFState]:
    """One floating-point step. a: float[*shape] input; t: int32 Lava time step. -> bool[*shape] spikes.

    `resets` / `refractory`: the static shortcuts of `loihi_lif.step`.
    """
    u0, v0 = s.u, s.v
    if resets == "always":
        u0, v0 = jnp.zeros_like(u0), jnp.zeros_like(v0)
    elif resets == "param":
        k = jnp.maximum(p.reset_interval, 1)
        reset = (p.reset_interval > 0) & (t % k == p.reset_offset % k)
        u0, v0 = jnp.where(reset, 0, u0), jnp.where(reset, 0, v0)
    u = u0 * (1 - p.du) + a
    v = v0 * (1 - p.dv) + u + p.bias
    if refractory:
        v = jnp.where(s.end < t, v, v0)
    spiked = v > p.vth
    end = jnp.where(spiked, t + p.refractory_period, s.end) if refractory else s.end
    return spiked, FloatLIFState(u, jnp.where(spiked, 0, v), end)
