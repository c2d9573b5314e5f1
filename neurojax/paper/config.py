"""Schema of configs/paper.toml: every neuron parameter and weight of the paper's appendix tables."""
from __future__ import annotations

import dataclasses

from neurojax.paper.actor import ActorConfig
from neurojax.paper.circuits import CircuitsConfig
from neurojax.paper.component import NeuronConfig
from neurojax.engine.config import choices, rng
from neurojax.paper.dnf import InhibitorConfig, MemoryConfig, SelectiveConfig
from neurojax.paper.nsm import NSMConfig
from neurojax.paper.relational import RelationalConfig
from neurojax.paper.servo_tracking import TrackingConfig


# The classifier's output order, the network's class order; the world's socket list must equal it
# (robot.socketboard.SOCKETS, checked where the two meet: neurojax.experiments).
CLASSES: tuple[str, ...] = ("usb", "ethernet", "hdmi", "displayport")

@dataclasses.dataclass(frozen=True)
class InputConfig:
    """The 80x80 input LIF field that turns each event frame into spikes (paper, Data Capture)."""

    neuron: NeuronConfig
    event_weight: int = dataclasses.field(default=2, metadata=rng(-256, 255))
    shape: tuple[int, int] = (80, 80)


@dataclasses.dataclass(frozen=True)
class ReadoutConfig:
    """Evidence read-out of the classifier: one LIF per class integrating its output spikes, with
    lateral inhibition, so the circuits see one class at a time (a choice; the paper leaves it open)."""

    neuron: NeuronConfig
    from_classifier: int = dataclasses.field(default=4, metadata=rng(-256, 255))
    lateral: int = dataclasses.field(default=-8, metadata=rng(-256, 255))
    from_cod: int = dataclasses.field(default=0, metadata=rng(-256, 0))  # the CoD clears the evidence


@dataclasses.dataclass(frozen=True)
class ClassifierLinkConfig:
    from_gated: int = dataclasses.field(default=1, metadata=rng(-256, 255))
    weights: str = ""  # path of a classifier .npz; empty: the weights shipped in the package
    readout: ReadoutConfig | None = None


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Defaults of a home-pose run (`neurojax run`)."""

    target: str = dataclasses.field(default="usb", metadata=choices(*CLASSES))
    steps: int = dataclasses.field(default=300, metadata=rng(1, 100000))
    seed: int = dataclasses.field(default=0, metadata=rng(0, 2**31 - 1))
    numerics: str = dataclasses.field(default="fixed", metadata=choices("fixed", "float"))
    scene: str = "scene.toml"  # camera / DVS config, relative to configs/
    peak_min: int = dataclasses.field(default=10, metadata=rng(1, 6400))  # spiking neurons = a peak


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    input: InputConfig
    selective: SelectiveConfig
    inhibitor: InhibitorConfig
    memory: MemoryConfig
    relational: RelationalConfig
    classifier: ClassifierLinkConfig
    circuits: CircuitsConfig
    nsm: NSMConfig
    actor: ActorConfig
    tracking: TrackingConfig = dataclasses.field(default_factory=TrackingConfig)
    run: RunConfig = dataclasses.field(default_factory=RunConfig)
