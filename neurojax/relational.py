"""Relational-network gating: select-neuron field (input AND selective peak) summed over quadrants."""
from __future__ import annotations

import dataclasses

import numpy as np

from neurojax.components import Component, NeuronConfig
from neurojax.config import rng
from neurojax.connections import BlockSum, OneToOne
from neurojax.network import Connect


@dataclasses.dataclass(frozen=True)
class RelationalConfig:
    select_neuron: NeuronConfig
    gated_neuron: NeuronConfig
    from_input: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    from_selective: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    to_gated: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    blocks: tuple[int, int] = (2, 2)  # quadrants: the 80x80 field onto a 40x40 gated field


def gating(cfg: RelationalConfig, source: str, shape) -> Component:
    """Select field (LIF Reset coincidence of `source` and selective spikes) -> gated field.

    The paper's four quadrant matrices M_ij are identity maps scaled by `to_gated` (its weight table
    gives one value): each gated pixel sums the same pixel of the four quadrants.
    """
    by, bx = cfg.blocks
    gated_shape = (shape[0] // by, shape[1] // bx)
    return Component(
        {"select": cfg.select_neuron.spec(shape), "gated": cfg.gated_neuron.spec(gated_shape)},
        (Connect(source, "select", OneToOne(weight=cfg.from_input)),
         Connect("selective", "select", OneToOne(weight=cfg.from_selective)),
         Connect("select", "gated", BlockSum(weights=np.full((by, bx), cfg.to_gated)))))
