"""Loihi weight quantisation as Lava's bit-accurate Dense/Sparse models apply it, once, at build.

truncate toward 0 -> sign mode (excitatory / inhibitory / mixed) -> clip to the 8-bit range of
the mode -> drop n = 8 - num_weight_bits (+1 if mixed) low bits (floor; toward 0 if inhibitory).
`weight_exp` scales the summed activation afterwards (see `scale_activation`).
"""
from __future__ import annotations

import numpy as np

from jax import Array

SIGN_MODES = ("excitatory", "inhibitory", "mixed")


def sign_mode(values: np.ndarray) -> str:
    """Lava's sign mode of a set of weight values (zeros included)."""
    values = np.asarray(values)
    if values.size == 0 or values.min() >= 0:
        return "excitatory"
    if values.max() <= 0:
        return "inhibitory"
    return "mixed"


def quantize(w: np.ndarray, mode: str, num_weight_bits: int = 8) -> np.ndarray:
    """Effective int32 weights of `w` (any float/int array) under sign `mode` and `num_weight_bits`."""
    if mode not in SIGN_MODES:
        raise ValueError(f"sign_mode {mode!r}; allowed: {', '.join(SIGN_MODES)}")
    w = np.trunc(np.asarray(w, np.float64)).astype(np.int64)
    lo, hi = {"excitatory": (0, 255), "inhibitory": (-255, 0), "mixed": (-256, 255)}[mode]
    w = np.clip(w, lo, hi)
    n = 8 - num_weight_bits + (1 if mode == "mixed" else 0)
    if mode == "inhibitory":
        w = -((-w >> n) << n)
    else:
        w = (w >> n) << n
    return w.astype(np.int32)


def scale_activation(acc: Array, weight_exp: int) -> Array:
    """acc << weight_exp, or floor(acc / 2^-weight_exp) for a negative exponent (after the sum)."""
    if weight_exp >= 0:
        return acc << weight_exp
    return acc >> (-weight_exp)


def validate_bits(where: str, num_weight_bits: int, weight_exp: int) -> None:
    if not 1 <= num_weight_bits <= 8:
        raise ValueError(f"{where}: num_weight_bits = {num_weight_bits} is outside 1..8")
    if not -8 <= weight_exp <= 7:
        raise ValueError(f"{where}: weight_exp = {weight_exp} is outside -8..7")
