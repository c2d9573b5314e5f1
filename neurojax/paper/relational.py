"""Relational-network gating: select-neuron field (input AND selective peak) summed over quadrants."""
from __future__ import annotations

import dataclasses

import numpy as np

from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import rng
from neurojax.engine.connections import BlockSum, Convolution, OneToAll, OneToOne
from neurojax.engine.network import Connect


@dataclasses.dataclass(frozen=True)
class RelationalConfig:
    select_neuron: NeuronConfig
    gated_neuron: NeuronConfig
    from_input: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    from_selective: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    to_gated: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    blocks: tuple[int, int] = (2, 2)  # quadrants: the 80x80 field onto a 40x40 gated field
    gate_radius: int = dataclasses.field(default=0, metadata=rng(0, 40))  # 0: the paper's one-to-one
    servo_gate_radius: int = dataclasses.field(default=0, metadata=rng(0, 40))  # during EB2; 0: gate_radius throughout
    gate_neuron: NeuronConfig = dataclasses.field(
        default_factory=lambda: NeuronConfig(model="reset", du=4095, dv=4095, vth=0))

    def problems(self) -> dict[str, str]:
        """The servo box grows the gate's box and counts one inner hit as enough (`gating`'s taps assume vth 0)."""
        if not self.servo_gate_radius:
            return {}
        if not self.gate_radius or self.servo_gate_radius <= self.gate_radius:
            why = f"must be 0 (off) or above gate_radius = {self.gate_radius} (which must be > 0)"
            return {"servo_gate_radius": why}
        if self.gate_neuron.vth:
            return {"gate_neuron.vth": "must be 0 while servo_gate_radius is on: a relay neuron fires on one inner hit"}
        return {}


def gating(cfg: RelationalConfig, source: str, shape) -> Component:
    """Select field (LIF Reset coincidence of `source` and selective spikes) -> gated field.

    The paper's four quadrant matrices M_ij are identity maps scaled by `to_gated` (its weight table
    gives one value): each gated pixel sums the same pixel of the four quadrants. With
    `gate_radius` r > 0 the selective DNF opens the gate through relay fields that fire within a
    (2r+1)^2 box around each peak spike, so a peak smaller than its socket still passes the whole
    socket (the paper: "the activation peak should be marginally larger than the socket"). The box
    is a row OR (`gate_row`) then a column OR (`gate`): 2(2r+1) synapses per neuron, not (2r+1)^2.
    With `servo_gate_radius` R > r the box grows to (2R+1)^2 while the EB2 intention is on: each stage's
    inner taps weigh V + 1 and its outer taps 1, against vth V = 2(R - r), and EB2 adds V, so the outer
    taps alone never open it (servoing needs the whole socket, which at close range outgrows r).
    """
    by, bx = cfg.blocks
    gated_shape = (shape[0] // by, shape[1] // bx)
    pops = {"select": cfg.select_neuron.spec(shape), "gated": cfg.gated_neuron.spec(gated_shape)}
    conns = [Connect(source, "select", OneToOne(weight=cfg.from_input)),
             Connect("select", "gated", BlockSum(weights=np.full((by, bx), cfg.to_gated)))]
    if cfg.gate_radius:
        r, R = cfg.gate_radius, max(cfg.servo_gate_radius, cfg.gate_radius)
        v = 2 * (R - r)
        taps = np.where(np.abs(np.arange(-R, R + 1)) <= r, v + 1, 1)
        neuron = dataclasses.replace(cfg.gate_neuron, vth=cfg.gate_neuron.vth + v)
        pops["gate_row"] = neuron.spec(shape)
        pops["gate"] = neuron.spec(shape)
        conns += [Connect("selective", "gate_row", Convolution(kernel=taps[None, :]), "gate.dilate_x"),
                  Connect("gate_row", "gate", Convolution(kernel=taps[:, None]), "gate.dilate_y"),
                  Connect("gate", "select", OneToOne(weight=cfg.from_selective))]
        if v:
            conns += [Connect("eb2_intention", "gate_row", OneToAll(weight=v), "gate.servo_x"),
                      Connect("eb2_intention", "gate", OneToAll(weight=v), "gate.servo_y")]
    else:
        conns.append(Connect("selective", "select", OneToOne(weight=cfg.from_selective)))
    return Component(pops, tuple(conns))
