"""The networks the bridges export: the shipped classifier alone, and the paper's whole pipeline."""
from __future__ import annotations

from typing import NamedTuple

from neurojax.engine.network import Network, NetworkSpec, build

TARGETS = ("classifier", "pipeline")


class Exported(NamedTuple):
    """A built network with what an exporter needs to name its ends."""

    net: Network
    outputs: tuple[str, ...]               # populations whose spikes are the network's answer
    input_shapes: dict[str, tuple]         # NIR / netx shapes of the inputs (the engine's may be flat)
    description: str


def classifier() -> Exported:
    """The shipped classifier (neurojax/data/classifier.npz) fed by the input `events` (1 x 40 x 40)."""
    from neurojax.paper.classifier import deploy

    wt = deploy.load_weights()
    d = deploy.load_deployed("events", "cls_", wt)
    n = wt.model.size
    spec = NetworkSpec(d.populations, d.connections, inputs={"events": (n * n,)}, numerics="fixed")
    return Exported(build(spec), (d.output,), {"events": (1, n, n)},
                    "neurojax's shipped socket classifier (spiking CNN), Loihi 2 fixed point")


def pipeline(config: str | None = None, overrides=()) -> Exported:
    """The paper's pipeline (configs/paper.toml or `config`) in fixed point."""
    from neurojax.paper import build_pipeline, load_config

    p = build_pipeline(load_config(config, overrides), numerics="fixed")
    return Exported(p.net, (p.classifier_out, "actor"), {},
                    "the paper's pipeline: DNFs, relational gate, classifier, circuits, NSM, actor")


def load(target: str, config: str | None = None, overrides=()) -> Exported:
    """`classifier` or `pipeline` (ValueError otherwise)."""
    if target not in TARGETS:
        raise ValueError(f"network {target!r}; allowed: {', '.join(TARGETS)}")
    return classifier() if target == "classifier" else pipeline(config, overrides)
