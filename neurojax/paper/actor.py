"""Visual-servoing actor: five LIF Reset neurons [-z, -y, +y, +x, -x] reading the selective DNF.

The weights are the paper's two directional fields (Figure 4): in the x field the left half of the
image drives -x and the right half +x; in the y field the top drives +y and the bottom -y; a small
disc around the point under the peg drives -z (and neither x nor y). The EB2 intention adds a
constant drive so the neurons only reach threshold once the right socket is found.

With the camera beside the peg, a socket right under the peg drifts down the image as the arm
descends (parallax) and leaves the view in the last centimetres. An optional latch neuron
(`latch_weight` > 0) holds the descent on once -z has fired and, through `latch_to_y`, silences the
y neurons meanwhile: the drift is the descent's own, not a misalignment, while x stays corrected.

With `x_source = "select"` x centres the target socket's events rather than the peak on its
outline: two relay neurons ("centre", [+x, -x]) count the relational select field's spikes (the
socket's events inside the gate) in the right and left halves and fire, only while the EB2
intention drives them, when their half's count reaches threshold; they drive +x and -x in place of
the peak. The -z region is then a band of rows: the peak need only be aligned in y to descend.

With `y_source = "select"` y is centred the same way once the peak is inside that band (made as
tall as a socket, `z_radius`, so a peak on the socket's top or bottom edge is inside): the select spikes
within `y_band` rows of the servo point's row, above minus below,
drive +y ("centre_y", only during EB2, on a step whose difference reaches threshold), and below minus
above drive -y. Two balance neurons sum the same differences leakily over ~10 steps and inhibit -z
while either is above threshold, so the peak in the band descends only once the socket's events
balance across the row under the peg.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import choices, rng
from neurojax.engine.connections import Dense, OneToAll, OneToOne, Sparse
from neurojax.engine.network import Connect

DIRECTIONS = ("-z", "-y", "+y", "+x", "-x")


@dataclasses.dataclass(frozen=True)
class ActorConfig:
    neuron: NeuronConfig
    from_selective: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    from_eb2: int = dataclasses.field(default=37, metadata=rng(-256, 255))
    z_centre: tuple[float, float] = (40.0, 40.0)  # (row, col) of the field point under the peg
    z_radius: float = dataclasses.field(default=4.0, metadata=rng(0, 80))
    stride: int = dataclasses.field(default=1, metadata=rng(1, 16))  # weight every stride-th pixel
    latch_weight: int = dataclasses.field(default=0, metadata=rng(0, 255))  # 0: no descent latch
    latch_neuron: NeuronConfig = dataclasses.field(
        default_factory=lambda: NeuronConfig(model="lif", du=2048, dv=2048, vth=4))
    latch_self: int = dataclasses.field(default=8, metadata=rng(0, 255))
    latch_release: int = dataclasses.field(default=-255, metadata=rng(-256, 0))  # EB2 CoS -> latch: contact ends the hold
    latch_to_y: int = dataclasses.field(default=0, metadata=rng(-256, 0))  # latch -> -y and +y: no y commands while descending
    x_source: str = dataclasses.field(default="selective", metadata=choices("selective", "select"))
    from_select: int = dataclasses.field(default=1, metadata=rng(0, 255))  # per select spike onto its half's centre neuron
    centre_neuron: NeuronConfig = dataclasses.field(  # vth - centre_from_eb2: the half's count that fires it
        default_factory=lambda: NeuronConfig(model="reset", du=4095, dv=4095, vth=208))
    centre_from_eb2: int = dataclasses.field(default=200, metadata=rng(0, 255))
    centre_to_actor: int = dataclasses.field(default=30, metadata=rng(0, 255))
    y_source: str = dataclasses.field(default="selective", metadata=choices("selective", "select"))
    y_band: float = dataclasses.field(default=24.0, metadata=rng(1, 80))  # half-height (px) of the rows the y neurons read
    centre_y_neuron: NeuronConfig = dataclasses.field(  # vth - centre_from_eb2: the step's imbalance that fires it
        default_factory=lambda: NeuronConfig(model="reset", du=4095, dv=4095, vth=204))
    balance_neuron: NeuronConfig = dataclasses.field(  # u a leaky sum of the imbalance; fires every step above vth
        default_factory=lambda: NeuronConfig(model="lif", du=410, dv=4095, vth=15))
    balance_to_z: int = dataclasses.field(default=-255, metadata=rng(-256, 0))  # outweighs the largest peak in the band


def direction_fields(cfg: ActorConfig, shape) -> np.ndarray:
    """int[5, H*W] weights from the selective DNF to the actor, in DIRECTIONS order."""
    H, W = shape
    r, c = np.mgrid[0:H, 0:W] + 0.5
    r0, c0 = cfg.z_centre
    band = cfg.x_source == "select" or cfg.y_source == "select"
    z = np.abs(r - r0) <= cfg.z_radius if band else np.hypot(r - r0, c - c0) <= cfg.z_radius
    on = (np.mgrid[0:H, 0:W] % cfg.stride == 0).all(axis=0) & ~z
    x_on = on & (cfg.x_source != "select")  # with x read from the select field the peak drives no x neuron
    regions = [z, on & (r > r0), on & (r <= r0), x_on & (c > c0), x_on & (c <= c0)]
    return np.stack([cfg.from_selective * m.reshape(-1) for m in regions]).astype(np.int32)


def select_fields(cfg: ActorConfig, shape) -> np.ndarray:
    """int[2, H*W] weights from the select field to the centre neurons [+x, -x]: each spike by its half."""
    H, W = shape
    right = (np.mgrid[0:H, 0:W][1] + 0.5 > cfg.z_centre[1]).reshape(-1)
    return (cfg.from_select * np.stack([right, ~right])).astype(np.int32)


def select_y_fields(cfg: ActorConfig, shape) -> tuple[np.ndarray, np.ndarray]:
    """Weights int[2, H*W] from the select field's band of rows: (above, below) the servo point's row."""
    H, W = shape
    r = np.mgrid[0:H, 0:W][0] + 0.5
    r0 = cfg.z_centre[0]
    inside = np.abs(r - r0) <= cfg.y_band
    halves = np.stack([(inside & (r <= r0)).reshape(-1), (inside & (r > r0)).reshape(-1)])
    return tuple(cfg.from_select * halves.astype(np.int32))


def actor(cfg: ActorConfig, shape) -> Component:
    pops = {"actor": cfg.neuron.spec(len(DIRECTIONS))}
    conns = [Connect("selective", "actor", Sparse(weights=direction_fields(cfg, shape))),
             Connect("eb2_intention", "actor", OneToAll(weight=cfg.from_eb2))]
    if cfg.x_source == "select":
        to_x = np.zeros((len(DIRECTIONS), 2), np.int32)
        to_x[[DIRECTIONS.index("+x"), DIRECTIONS.index("-x")], [0, 1]] = cfg.centre_to_actor
        pops["centre"] = cfg.centre_neuron.spec(2)
        conns += [Connect("select", "centre", Sparse(weights=select_fields(cfg, shape)), "centre.halves"),
                  Connect("eb2_intention", "centre", OneToAll(weight=cfg.centre_from_eb2)),
                  Connect("centre", "actor", Dense(weights=to_x))]
    if cfg.y_source == "select":
        # each neuron gains one half's spikes and loses the other's, through two single-sign connections
        # (a mixed-sign Loihi weight drops its lowest bit, which would round a weight of 1 away)
        above, below = select_y_fields(cfg, shape)
        gain, loss = np.stack([above, below]), -np.stack([below, above])
        to_y = np.zeros((len(DIRECTIONS), 2), np.int32)
        to_y[[DIRECTIONS.index("+y"), DIRECTIONS.index("-y")], [0, 1]] = cfg.centre_to_actor
        to_z = np.zeros((len(DIRECTIONS), 2), np.int32)
        to_z[DIRECTIONS.index("-z")] = cfg.balance_to_z
        pops["centre_y"] = cfg.centre_y_neuron.spec(2)
        pops["balance"] = cfg.balance_neuron.spec(2)
        conns += [Connect("select", "centre_y", Sparse(weights=gain), "centre_y.gain"),
                  Connect("select", "centre_y", Sparse(weights=loss), "centre_y.loss"),
                  Connect("eb2_intention", "centre_y", OneToAll(weight=cfg.centre_from_eb2)),
                  Connect("centre_y", "actor", Dense(weights=to_y)),
                  Connect("select", "balance", Sparse(weights=gain), "balance.gain"),
                  Connect("select", "balance", Sparse(weights=loss), "balance.loss"),
                  Connect("balance", "actor", Dense(weights=to_z))]
    if cfg.latch_weight:
        down = np.zeros((1, len(DIRECTIONS)), np.int32)
        down[0, 0] = 1
        hold = np.zeros((len(DIRECTIONS), 1), np.int32)
        hold[0, 0] = cfg.latch_weight
        hold[[DIRECTIONS.index("-y"), DIRECTIONS.index("+y")], 0] = cfg.latch_to_y
        pops["descend"] = cfg.latch_neuron.spec(1)
        conns += [Connect("actor", "descend", Dense(weights=down)),
                  Connect("descend", "descend", OneToOne(weight=cfg.latch_self), "descend.hold"),
                  Connect("descend", "actor", Dense(weights=hold)),
                  Connect("eb2_cos", "descend", OneToOne(weight=cfg.latch_release))]
        if cfg.y_source == "select":  # the descent's drift unbalances the socket's rows: no y, no hold on -z
            conns += [Connect("descend", "centre_y", OneToAll(weight=cfg.latch_to_y)),
                      Connect("descend", "balance", OneToAll(weight=cfg.latch_to_y))]
    return Component(pops, tuple(conns))
