"""Loihi 2 integer arithmetic, exact in int32 (no x64): decays, 24-bit wrap, saturation, shifts.

Lava forms the decay product `x * (4096 - k)` in int64; it reaches 2^35. Splitting
|x| = q * 4096 + r gives (|x| * m) >> 12 = q * m + ((r * m) >> 12) exactly, with every term
below 2^24, so the whole update stays in int32 on any device.
"""
from __future__ import annotations

import jax.numpy as jnp
from jax import Array

V_MAX = (1 << 23) - 1  # v saturates at +-(2^23 - 1)
U_WRAP = 1 << 24       # u wraps like a 24-bit two's-complement number
STATE_SCALE = 6        # synaptic input and threshold are shifted left by 6 bits


def decay12(x: Array, k: Array) -> Array:
    """sign(x) * floor(|x| * (4096 - k) / 4096) for |x| < 2^24 and 0 <= k <= 4096 (Lava's decay)."""
    m = jnp.int32(4096) - k.astype(jnp.int32)
    ax = jnp.abs(x)
    mag = (ax >> 12) * m + (((ax & 4095) * m) >> 12)
    return jnp.where(x < 0, -mag, mag)


def wrap24(x: Array) -> Array:
    """Lava's single 24-bit wrap of u: x > 2^23 -> x - 2^24; x <= -2^23 -> x + 2^24."""
    half = jnp.int32(1 << 23)
    return jnp.where(x > half, x - U_WRAP, jnp.where(x <= -half, x + U_WRAP, x))


def saturate(x: Array) -> Array:
    """Clip v to the signed 24-bit range +-(2^23 - 1)."""
    return jnp.clip(x, -V_MAX, V_MAX)


def shift(x: Array, e: Array) -> Array:
    """x << e for e >= 0, arithmetic x >> -e (floor) for e < 0, elementwise."""
    e = jnp.asarray(e, jnp.int32)
    return jnp.where(e >= 0, x << jnp.maximum(e, 0), x >> jnp.maximum(-e, 0))
