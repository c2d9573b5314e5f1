"""The neural state machine: EB1 (search) and EB2 (servoing) intentions, CoS, CoD and precondition."""
from __future__ import annotations

import dataclasses

from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import rng
from neurojax.engine.connections import AllToOne, OneToAll, OneToOne
from neurojax.engine.network import Connect

W = dict(metadata=rng(-256, 255))


@dataclasses.dataclass(frozen=True)
class NSMConfig:
    eb1_intention: NeuronConfig
    eb1_cos: NeuronConfig
    eb1_cod: NeuronConfig
    precondition: NeuronConfig
    eb2_intention: NeuronConfig
    eb2_cos: NeuronConfig
    match_to_cos: int = dataclasses.field(default=2, **W)
    nonmatch_to_cod: int = dataclasses.field(default=2, **W)
    eb1_to_cos: int = dataclasses.field(default=2, **W)
    eb1_to_selective: int = dataclasses.field(default=0, **W)
    cos_to_eb1: int = dataclasses.field(default=-100, **W)
    cod_to_selective: int = dataclasses.field(default=-120, **W)
    cos_to_precondition: int = dataclasses.field(default=-100, **W)
    precondition_to_eb2: int = dataclasses.field(default=-1, **W)
    eb2_to_cos: int = dataclasses.field(default=2, **W)
    eb2_cos_to_eb2: int = dataclasses.field(default=-100, **W)
    contact_to_eb2_cos: int = dataclasses.field(default=2, **W)
    eb2_to_cod: int = dataclasses.field(default=0, **W)  # not in the paper: servoing silences the search's CoD
    eb2_self: int = dataclasses.field(default=0, **W)    # not in the paper: the EB2 intention holds itself on
    eb2_to_memory: int = dataclasses.field(default=0, **W)  # not in the paper: servoing clears the memory DNF
    eb2_to_selective: int = dataclasses.field(default=0, **W)  # not in the paper: servoing makes the peak follow its input


def nsm(cfg: NSMConfig, contact: str) -> Component:
    """Single-neuron nodes wired as the paper's Figure 5 (connections from its Weight Values table).

    Zero-weight connections (the paper's EB1 intention -> selective DNF) are left out: they carry nothing.
    """
    pops = {name: getattr(cfg, name).spec(1) for name in
            ("eb1_intention", "eb1_cos", "eb1_cod", "precondition", "eb2_intention", "eb2_cos")}
    wires = [
        ("match", "eb1_cos", AllToOne, cfg.match_to_cos),
        ("nonmatch", "eb1_cod", AllToOne, cfg.nonmatch_to_cod),
        ("eb1_intention", "eb1_cos", OneToOne, cfg.eb1_to_cos),
        ("eb1_intention", "selective", OneToAll, cfg.eb1_to_selective),
        ("eb1_cos", "eb1_intention", OneToOne, cfg.cos_to_eb1),
        ("eb1_cod", "selective", OneToAll, cfg.cod_to_selective),
        ("eb1_cos", "precondition", OneToOne, cfg.cos_to_precondition),
        ("precondition", "eb2_intention", OneToOne, cfg.precondition_to_eb2),
        ("eb2_intention", "eb2_cos", OneToOne, cfg.eb2_to_cos),
        ("eb2_cos", "eb2_intention", OneToOne, cfg.eb2_cos_to_eb2),
        (contact, "eb2_cos", OneToOne, cfg.contact_to_eb2_cos),
        ("eb2_intention", "eb1_cod", OneToOne, cfg.eb2_to_cod),
        ("eb2_intention", "eb2_intention", OneToOne, cfg.eb2_self),
        ("eb2_intention", "memory", OneToAll, cfg.eb2_to_memory),
        ("eb2_intention", "selective", OneToAll, cfg.eb2_to_selective),
    ]
    return Component(pops, tuple(Connect(s, d, kind(weight=w)) for s, d, kind, w in wires if w != 0))
