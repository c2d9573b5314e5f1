"""Shared pieces of the pipeline's component builders: neuron configs and the Component bundle."""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

from neurojax.engine.config import choices, rng
from neurojax.engine.network import Connect
from neurojax.engine.neurons.spec import RANGES, NeuronSpec


@dataclasses.dataclass(frozen=True)
class NeuronConfig:
    """One population's Loihi neuron parameters, as in the paper's Neuron Parameters table."""

    model: str = dataclasses.field(default="lif", metadata=choices("lif", "reset", "refractory"))
    # the ranges are the engine's (neurojax.engine.neurons.spec.RANGES): one owner of the register widths
    du: int = dataclasses.field(default=0, metadata=rng(*RANGES["du"]))
    dv: int = dataclasses.field(default=0, metadata=rng(*RANGES["dv"]))
    vth: int = dataclasses.field(default=1, metadata=rng(*RANGES["vth"]))
    bias_mant: int = dataclasses.field(default=0, metadata=rng(*RANGES["bias_mant"]))
    bias_exp: int = dataclasses.field(default=0, metadata=rng(*RANGES["bias_exp"]))
    reset_interval: int = dataclasses.field(default=1, metadata=rng(1, 1 << 16))
    reset_offset: int = dataclasses.field(default=0, metadata=rng(0, 1 << 16))
    refractory_period: int = dataclasses.field(default=0, metadata=rng(0, 1 << 16))
    u0: int = dataclasses.field(default=0, metadata=rng(*RANGES["u0"]))  # initial u
    v0: int = dataclasses.field(default=0, metadata=rng(*RANGES["v0"]))  # initial v

    def spec(self, shape) -> NeuronSpec:
        """The NeuronSpec of a population of this kind and `shape`."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        return NeuronSpec(shape, self.du, self.dv, self.vth, self.bias_mant, self.bias_exp,
                          reset_interval=self.reset_interval if self.model == "reset" else 0,
                          reset_offset=self.reset_offset if self.model == "reset" else 0,
                          refractory_period=self.refractory_period if self.model == "refractory" else 0,
                          u0=self.u0, v0=self.v0, model=self.model)


class Component(NamedTuple):
    """Populations and connections a pipeline stage adds to the network."""

    populations: dict[str, NeuronSpec]
    connections: tuple[Connect, ...]


def merge(*parts: Component) -> Component:
    """Join components, refusing duplicate population names."""
    pops: dict[str, NeuronSpec] = {}
    conns: list[Connect] = []
    for part in parts:
        dup = set(pops) & set(part.populations)
        if dup:
            raise ValueError(f"population names used twice: {sorted(dup)}")
        pops.update(part.populations)
        conns += part.connections
    return Component(pops, tuple(conns))
