"""Selective DNF with its global-inhibition neuron, and the memory DNF (paper, Selective DNF, Memory)."""
from __future__ import annotations

import dataclasses

from neurojax.engine import kernels
from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import choices, rng
from neurojax.engine.connections import AllToOne, Convolution, OneToAll, OneToOne
from neurojax.engine.network import Connect


@dataclasses.dataclass(frozen=True)
class KernelConfig:
    """A lava-dnf kernel. `kind = "multipeak"` reads amp_inh/width_inh as MultiPeakKernel does (size
    from width_inh); "selective" is SelectiveKernel(amp_exc, width_exc, global_inh)."""

    kind: str = dataclasses.field(default="multipeak", metadata=choices("multipeak", "selective"))
    amp_exc: float = dataclasses.field(default=0.0, metadata=rng(0, 255))
    width_exc: tuple[float, float] = (1.0, 1.0)
    amp_inh: float = dataclasses.field(default=0.0, metadata=rng(-255, 0))
    width_inh: tuple[float, float] = (1.0, 1.0)
    global_inh: float = dataclasses.field(default=0.0, metadata=rng(-255, 0))

    def build(self):
        if self.kind == "selective":
            return kernels.selective_kernel(self.amp_exc, self.width_exc, self.global_inh)
        return kernels.multipeak_kernel(self.amp_exc, self.width_exc, self.amp_inh, self.width_inh)


@dataclasses.dataclass(frozen=True)
class SelectiveConfig:
    neuron: NeuronConfig
    kernel: KernelConfig
    input_weight: int = dataclasses.field(default=8, metadata=rng(-256, 255))


@dataclasses.dataclass(frozen=True)
class InhibitorConfig:
    neuron: NeuronConfig
    from_selective: int = dataclasses.field(default=1, metadata=rng(-256, 255))
    to_selective: int = dataclasses.field(default=-10, metadata=rng(-256, 255))


@dataclasses.dataclass(frozen=True)
class MemoryConfig:
    neuron: NeuronConfig
    kernel: KernelConfig
    from_selective: int = dataclasses.field(default=8, metadata=rng(-256, 255))
    to_selective: int = dataclasses.field(default=-5, metadata=rng(-256, 255))
    source: str = dataclasses.field(default="selective", metadata=choices("selective", "gate"))
    from_cod: int = dataclasses.field(default=0, metadata=rng(0, 255))


def _field(name: str, neuron: NeuronConfig, kernel: KernelConfig, shape) -> Component:
    k, pad = kernel.build()
    return Component({name: neuron.spec(shape)},
                     (Connect(name, name, Convolution(kernel=k, padding_value=pad), f"{name}.kernel"),))


def selective(cfg: SelectiveConfig, inh: InhibitorConfig, source: str, shape) -> Component:
    """Selective DNF fed one-to-one by `source`, with one intermediary neuron for global inhibition."""
    field = _field("selective", cfg.neuron, cfg.kernel, shape)
    return Component(
        {**field.populations, "inhibitor": inh.neuron.spec(1)},
        field.connections + (
            Connect(source, "selective", OneToOne(weight=cfg.input_weight)),
            Connect("selective", "inhibitor", AllToOne(weight=inh.from_selective)),
            Connect("inhibitor", "selective", OneToAll(weight=inh.to_selective))))


def memory(cfg: MemoryConfig, shape) -> Component:
    """Memory DNF: excited one-to-one by the selective DNF (or by the relational gate, which spreads
    the peak over its socket), inhibiting the selective DNF back one-to-one; with `from_cod` the EB1
    CoD's spike lifts every memory neuron, committing the place the gate holds open at that moment."""
    field = _field("memory", cfg.neuron, cfg.kernel, shape)
    commit = (Connect("eb1_cod", "memory", OneToAll(weight=cfg.from_cod)),) if cfg.from_cod else ()
    return Component(field.populations, field.connections + (
        Connect(cfg.source, "memory", OneToOne(weight=cfg.from_selective)),
        Connect("memory", "selective", OneToOne(weight=cfg.to_selective))) + commit)
