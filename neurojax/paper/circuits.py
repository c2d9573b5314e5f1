"""Matching and non-matching circuits: classifier output AND / AND-NOT the user's desired socket."""
from __future__ import annotations

import dataclasses

from neurojax.paper.component import Component, NeuronConfig
from neurojax.engine.config import rng
from neurojax.engine.connections import OneToOne
from neurojax.engine.network import Connect


@dataclasses.dataclass(frozen=True)
class CircuitsConfig:
    match: NeuronConfig
    nonmatch: NeuronConfig
    from_user: int = dataclasses.field(default=2, metadata=rng(0, 255))
    from_classifier: int = dataclasses.field(default=2, metadata=rng(0, 255))


def circuits(cfg: CircuitsConfig, classifier_out: str, user: str, n_classes: int) -> Component:
    """Two groups of LIF Reset coincidence neurons, one per class.

    Matching: classifier + user input must coincide (vth is twice one input). Non-matching: a bias
    stands in for the negated user input, which inhibits its own class (paper footnote), so a class
    fires there when the classifier names it and the user did not ask for it.
    """
    return Component(
        {"match": cfg.match.spec(n_classes), "nonmatch": cfg.nonmatch.spec(n_classes)},
        (Connect(classifier_out, "match", OneToOne(weight=cfg.from_classifier)),
         Connect(user, "match", OneToOne(weight=cfg.from_user)),
         Connect(classifier_out, "nonmatch", OneToOne(weight=cfg.from_classifier)),
         Connect(user, "nonmatch", OneToOne(weight=-cfg.from_user))))
