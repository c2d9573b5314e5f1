"""Servo tracking (not in the paper): during EB2 the selective peak is renewed inside a window around itself.

The paper's selective DNF (3x3 kernel, taps sum 42, input weight 8) holds its peak by lateral
excitation alone: once formed it ignores its input, so when the arm moves the peak stays where it
was and the actor chases it off the board (docs/pipeline.md, `benchmarks/track_peak.py`). Here a
pacemaker neuron, on while the EB2 intention is, collapses the peak every `period` steps, and a
window field, open where the peak was and only during EB2, biases the re-forming peak to the input
inside it: the peak steps along with its socket instead of freezing.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import rng
from neurojax.engine.connections import Convolution, OneToAll, OneToOne
from neurojax.engine.network import Connect


@dataclasses.dataclass(frozen=True)
class TrackingConfig:
    period: int = dataclasses.field(default=0, metadata=rng(0, 10000))  # steps between renewals; 0: off
    collapse: int = dataclasses.field(default=-255, metadata=rng(-256, 0))  # pacemaker -> selective
    radius: int = dataclasses.field(default=7, metadata=rng(0, 40))  # window: the peak dilated by this box
    from_selective: int = dataclasses.field(default=1, metadata=rng(0, 255))  # per peak neuron in the box
    from_eb2: int = dataclasses.field(default=10, metadata=rng(0, 255))
    to_selective: int = dataclasses.field(default=5, metadata=rng(0, 255))  # the window's prior
    window_neuron: NeuronConfig = dataclasses.field(
        default_factory=lambda: NeuronConfig(model="lif", du=100, dv=4095, vth=500))


def tracking(cfg: TrackingConfig, shape) -> Component:
    """Pacemaker (integrates the EB2 intention, fires every `period` steps) and the window field."""
    n = 2 * cfg.radius + 1
    pace = NeuronConfig(model="lif", du=4095, dv=0, vth=cfg.period - 1)
    pops = {"pacemaker": pace.spec(1), "window": cfg.window_neuron.spec(shape)}
    conns = (Connect("eb2_intention", "pacemaker", OneToOne(weight=1)),
             Connect("pacemaker", "selective", OneToAll(weight=cfg.collapse)),
             Connect("selective", "window", Convolution(kernel=np.full((n, n), cfg.from_selective)), "window.dilate"),
             Connect("eb2_intention", "window", OneToAll(weight=cfg.from_eb2)),
             Connect("window", "selective", OneToOne(weight=cfg.to_selective)))
    return Component(pops, conns)
