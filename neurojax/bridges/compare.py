"""Run two networks on the same input and find their first difference (step, population, index, values)."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from neurojax.engine.network import Network, run

VARS = ("s", "u", "v")


class Difference(NamedTuple):
    """Where two runs first part: 1-based step, population, variable, flat neuron index and both values."""

    step: int
    population: str
    var: str
    index: int
    ours: int | float
    reference: int | float

    def __str__(self) -> str:
        return (f"first difference at step {self.step}, population {self.population}.{self.var}, "
                f"index {self.index}: {self.ours} (imported) != {self.reference} (reference)")


def random_input(net: Network, steps: int, seed: int = 0, rate: float = 0.1) -> dict[str, np.ndarray]:
    """Bernoulli(rate) spikes for every input of `net`, bool[steps, n] each, from one seeded generator."""
    rng = np.random.default_rng(seed)
    return {k: rng.random((steps, int(np.prod(s)))) < rate for k, s in net.spec.inputs.items()}


def _trace(net: Network, pops: tuple[str, ...], inputs: dict) -> dict[str, np.ndarray]:
    probes = tuple(f"{p}.{v}" for p in pops for v in VARS)
    probed = net.probe(probes)
    _, out = run(probed, probed.params, probed.state, inputs)
    return {k: np.asarray(v).reshape(v.shape[0], -1) for k, v in out.items()}


def first_difference(ours: Network, reference: Network, inputs: dict[str, np.ndarray]) -> Difference | None:
    """Run both networks on `inputs` with every shared population probed; None if bit-identical."""
    pops = tuple(p for p in reference.spec.populations if p in ours.spec.populations)
    if not pops:
        raise ValueError("the two networks share no population names to compare")
    a, b = _trace(ours, pops, inputs), _trace(reference, pops, inputs)
    steps = next(iter(a.values())).shape[0]
    for t in range(steps):
        for p in pops:
            for v in VARS:
                key = f"{p}.{v}"
                bad = np.flatnonzero(a[key][t] != b[key][t])
                if bad.size:
                    i = int(bad[0])
                    return Difference(t + 1, p, v, i, a[key][t, i].item(), b[key][t, i].item())
    return None
