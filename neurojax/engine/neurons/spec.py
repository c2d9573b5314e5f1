"""Neuron population specs named as in Lava: LIF, LIFReset, LIFRefractory.

One spec covers the three models: LIF is LIFReset without resets and LIFRefractory with a
refractory period of 0, so a single step function (per numerics) runs every population.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

ArrayLike = int | float | np.ndarray | list


@dataclasses.dataclass(frozen=True, eq=False)
class NeuronSpec:
    """A population of Loihi LIF neurons; every parameter is a Loihi integer (scalar or per neuron)."""

    shape: tuple[int, ...]
    du: ArrayLike = 0
    dv: ArrayLike = 0
    vth: ArrayLike = 10
    bias_mant: ArrayLike = 0
    bias_exp: ArrayLike = 0
    reset_interval: int = 0      # 0: never reset (LIF); k >= 1: LIFReset every k steps
    reset_offset: int = 0
    refractory_period: int = 0   # steps v stays frozen at 0 after a spike (LIFRefractory)
    u0: ArrayLike = 0            # initial u and v, fixed-point units
    v0: ArrayLike = 0
    model: str = "lif"           # "lif", "reset" or "refractory": the Lava process this mirrors

    @property
    def size(self) -> int:
        return math.prod(self.shape)


def reset_mode(spec: NeuronSpec) -> str:
    """The neuron step's static reset shortcut: "never" (reset_interval 0), "always" (1: every step
    starts from u = v = 0) or "param" (test the step against the params' interval and offset)."""
    return {0: "never", 1: "always"}.get(spec.reset_interval, "param")


def _shape(shape) -> tuple[int, ...]:
    return (int(shape),) if np.isscalar(shape) else tuple(int(s) for s in shape)


def LIF(shape, du=0, dv=0, vth=10, bias_mant=0, bias_exp=0, u=0, v=0) -> NeuronSpec:
    """Lava `LIF`: leaky integrate-and-fire with current u and voltage v."""
    return NeuronSpec(_shape(shape), du, dv, vth, bias_mant, bias_exp, u0=u, v0=v, model="lif")


def LIFReset(shape, du=0, dv=0, vth=10, bias_mant=0, bias_exp=0, reset_interval=1,
             reset_offset=0, u=0, v=0) -> NeuronSpec:
    """Lava `LIFReset`: u and v are zeroed when t % reset_interval == reset_offset % reset_interval."""
    return NeuronSpec(_shape(shape), du, dv, vth, bias_mant, bias_exp, reset_interval,
                      reset_offset, u0=u, v0=v, model="reset")


def LIFRefractory(shape, du=0, dv=0, vth=10, bias_mant=0, bias_exp=0, refractory_period=1,
                  u=0, v=0) -> NeuronSpec:
    """Lava `LIFRefractory`: after a spike at t, v is held at 0 through t + refractory_period."""
    return NeuronSpec(_shape(shape), du, dv, vth, bias_mant, bias_exp,
                      refractory_period=refractory_period, u0=u, v0=v, model="refractory")


# Allowed integer ranges of the fixed-point model (Loihi 2 neuron registers as Lava models them).
RANGES = {
    "du": (0, 4095),
    "dv": (0, 4095),
    "vth": (0, (1 << 17) - 1),          # vth << 6 must fit the 24-bit voltage
    "bias_exp": (-23, 7),               # negative values are arithmetic right shifts
    "bias_mant": (-(1 << 23) + 1, (1 << 23) - 1),
    "u0": (-(1 << 23) + 1, 1 << 23),
    "v0": (-(1 << 23) + 1, (1 << 23) - 1),
}


def validate(name: str, spec: NeuronSpec) -> None:
    """Raise ValueError naming the population and field for any out-of-range or mis-shaped value."""
    if any(s <= 0 for s in spec.shape):
        raise ValueError(f"population {name!r}: shape {spec.shape} must have positive sizes")
    for field, (lo, hi) in RANGES.items():
        val = np.asarray(getattr(spec, field))
        if val.ndim and val.shape not in (spec.shape, (spec.size,)):
            raise ValueError(f"population {name!r}: {field} has shape {val.shape}; expected a scalar, "
                             f"{spec.shape} or ({spec.size},)")
        if not np.all(np.equal(np.mod(val, 1), 0)):
            raise ValueError(f"population {name!r}: {field} must be an integer (Loihi register)")
        if val.size and (val.min() < lo or val.max() > hi):
            bad = val.min() if val.min() < lo else val.max()
            raise ValueError(f"population {name!r}: {field} = {int(bad)} is outside {lo}..{hi}")
    bias = _bias_eff(np.asarray(spec.bias_mant, np.int64), np.asarray(spec.bias_exp, np.int64))
    if np.abs(bias).max() > (1 << 23) - 1:
        raise ValueError(f"population {name!r}: bias_mant << bias_exp = {int(np.abs(bias).max())} "
                         f"exceeds the 24-bit voltage range")
    if spec.model == "reset" and spec.reset_interval < 1:
        raise ValueError(f"population {name!r}: reset_interval = {spec.reset_interval} must be >= 1")
    if spec.reset_interval < 0 or spec.reset_offset < 0:
        raise ValueError(f"population {name!r}: reset_interval and reset_offset must be >= 0")
    if not 0 <= spec.refractory_period <= (1 << 20):
        raise ValueError(f"population {name!r}: refractory_period = {spec.refractory_period} "
                         f"is outside 0..{1 << 20}")


def _bias_eff(mant: np.ndarray, exp: np.ndarray) -> np.ndarray:
    return np.where(exp >= 0, mant << np.maximum(exp, 0), mant >> np.maximum(-exp, 0))
