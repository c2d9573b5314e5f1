"""Build the whole pipeline as one neurojax network from a validated config."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from neurojax.engine import config as nconfig
from neurojax.engine import pytree
from neurojax.paper.actor import DIRECTIONS, actor
from neurojax.paper.circuits import circuits
from neurojax.paper.component import Component, merge
from neurojax.engine.connections import Dense, OneToAll, OneToOne
from neurojax.paper.dnf import memory, selective
from neurojax.engine.network import Connect, Network, NetworkSpec, build
from neurojax.paper.nsm import nsm
from neurojax.paper.config import CLASSES, PipelineConfig, ReadoutConfig
from neurojax.paper.relational import gating
from neurojax.paper.servo_tracking import tracking

INPUTS = ("events", "user", "contact")


@pytree.dataclass(data=("net",))
@dataclasses.dataclass(frozen=True, eq=False)
class Pipeline:
    """The built pipeline network and the names a caller needs (a pytree: the network is its leaves)."""

    net: Network
    cfg: PipelineConfig
    classes: tuple[str, ...]
    classifier_out: str  # population whose spikes are the classification (read-out or CNN output)
    directions: tuple[str, ...] = DIRECTIONS

    def user_input(self, target: str) -> np.ndarray:
        """One-hot user input naming the desired socket."""
        if target not in self.classes:
            raise ValueError(f"target {target!r}; allowed: {', '.join(self.classes)}")
        return np.eye(len(self.classes), dtype=bool)[self.classes.index(target)]


def load_config(path: str | Path | None = None, overrides=()) -> PipelineConfig:
    """Load and validate a pipeline config (default configs/paper.toml)."""
    return nconfig.load(path or nconfig.config_dir() / "paper.toml", PipelineConfig, overrides)


def _readout(cfg: ReadoutConfig, source: str, n: int) -> Component:
    lateral = np.full((n, n), cfg.lateral) * (1 - np.eye(n, dtype=int))
    conns = [Connect(source, "readout", OneToOne(weight=cfg.from_classifier))]
    if cfg.lateral:
        conns.append(Connect("readout", "readout", Dense(weights=lateral), "readout.lateral"))
    if cfg.from_cod:
        conns.append(Connect("eb1_cod", "readout", OneToAll(weight=cfg.from_cod)))
    return Component({"readout": cfg.neuron.spec(n)}, tuple(conns))


def build_pipeline(cfg: PipelineConfig, numerics: str | None = None, probes: tuple[str, ...] = (),
                   classifier=None) -> Pipeline:
    """The pipeline network with external inputs events (80x80 spikes), user (one-hot) and contact.

    `classifier` is a `neurojax.paper.classifier.deploy.Deployed` (default: the shipped trained network).
    """
    from neurojax.paper.classifier import deploy

    shape = tuple(cfg.input.shape)
    source = Component({"input": cfg.input.neuron.spec(shape)},
                       (Connect("events", "input", OneToOne(weight=cfg.input.event_weight)),))
    cls = classifier or deploy.load_deployed("gated", "cls_", cfg.classifier.weights or None,
                                             input_weight=cfg.classifier.from_gated)
    n = len(CLASSES)
    parts = [source, selective(cfg.selective, cfg.inhibitor, "input", shape), memory(cfg.memory, shape),
             gating(cfg.relational, "input", shape), Component(cls.populations, cls.connections)]
    out = cls.output
    if cfg.classifier.readout is not None:
        parts.append(_readout(cfg.classifier.readout, cls.output, n))
        out = "readout"
    parts += [circuits(cfg.circuits, out, "user", n), nsm(cfg.nsm, "contact"), actor(cfg.actor, shape)]
    if cfg.tracking.period:
        parts.append(tracking(cfg.tracking, shape))
    comp = merge(*parts)
    spec = NetworkSpec(comp.populations, comp.connections,
                       inputs={"events": shape, "user": (n,), "contact": (1,)},
                       probes=tuple(probes), numerics=numerics or cfg.run.numerics)
    return Pipeline(build(spec), cfg, CLASSES, out)
