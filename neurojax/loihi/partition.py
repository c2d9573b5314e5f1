"""Partition a built Network onto Loihi neurocores, chips and boards, as Lava's compiler does.

One net object per destination population with all its incoming connections. A net object is split
into equal contiguous slices of its flat neurons; while the worst slice is over a limit by a ratio r
the number of slices is multiplied by ceil(r), until every core meets every limit: neurons, synaptic-memory words, fan-in axons,
and fan-out axons (one per source neuron and destination core it reaches). This reproduces the
lava-dl PilotNet log (a 2560 -> 100 dense layer: 61440 words -> 6 parts -> 12 cores). Cores are
packed in population order onto chips (`usable_cores_per_chip`) and chips onto boards. Deterministic.

Two layouts: "standard" (every synapse stored, as the Lava compiler does for Sparse/Dense and the
expanded lava-dnf Convolution) and "shared" (Convolution and Conv2d stored as one kernel copy per
core plus one routing word per input axon: Loihi 2's convolutional synapse encoding, assumed here).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from neurojax.loihi.hardware import Hardware
from neurojax.loihi.resources import LAYOUTS, fanout, slice_cost


class Core(NamedTuple):
    pop: str          # destination population (net object) this core belongs to
    lo: int           # first flat neuron of the population on this core
    hi: int           # one past the last
    synapses: int     # stored synapses of all incoming connections
    words: int        # synaptic-memory words
    fanin: int        # input axons
    fanout: int       # output axons: (source neuron, destination core) pairs
    index: int        # global core number
    chip: int
    over_limit: bool  # a single neuron that no split can bring within the limits

    @property
    def neurons(self) -> int:
        return self.hi - self.lo


class Partition(NamedTuple):
    layout: str
    cores: tuple[Core, ...]
    chips: int
    boards: int

    def of(self, pop: str) -> tuple[Core, ...]:
        return tuple(c for c in self.cores if c.pop == pop)


def _incoming(net, pop: str):
    return [c.conn for c in net.connections.values() if c.dst == pop]


def _cost(net, pop: str, lo: int, hi: int, hw: Hardware, layout: str) -> tuple[int, int, int]:
    costs = [slice_cost(conn, lo, hi, hw, layout) for conn in _incoming(net, pop)]
    return tuple(int(sum(c[i] for c in costs)) for i in range(3))


def _ratio(neurons: int, words: int, fanin: int, fanout_: int, hw: Hardware) -> float:
    k = hw.core
    return max(neurons / k.max_neurons, words / k.syn_mem_words,
               fanin / k.max_fanin_axons, fanout_ / k.max_fanout_axons)


def _split(lo: int, hi: int, parts: int) -> list[tuple[int, int]]:
    edges = np.linspace(lo, hi, min(parts, hi - lo) + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _fit(net, pop, lo, hi, hw, layout, fanout_of=None) -> list[tuple[int, int, tuple, bool]]:
    """Split [lo, hi) into equal slices, multiplying the count by ceil(worst ratio) until all fit.

    Returns (lo, hi, (synapses, words, fanin), over_limit) per slice.
    """
    parts = 1
    while True:
        slices = _split(lo, hi, parts)
        costs = [_cost(net, pop, a, b, hw, layout) for a, b in slices]
        ratios = [_ratio(b - a, c[1], c[2], fanout_of(a, b) if fanout_of else 0, hw)
                  for (a, b), c in zip(slices, costs)]
        worst = max(ratios)
        if worst <= 1 or parts >= hi - lo:
            return [(a, b, c, r > 1) for (a, b), c, r in zip(slices, costs, ratios)]
        parts = min(hi - lo, parts * math.ceil(worst))


def _reach(net, slices: dict[str, list[tuple[int, int]]], hw: Hardware) -> dict[str, np.ndarray]:
    """Source population -> bool[n_src, n_cores]: whether neuron i has a synapse on core j."""
    order = [(p, lo, hi) for p, ss in slices.items() for lo, hi in ss]
    out = {}
    for c in net.connections.values():
        if c.src not in net.spec.populations:
            continue
        r = out.setdefault(c.src, np.zeros((net.spec.populations[c.src].size, len(order)), bool))
        for j, (p, lo, hi) in enumerate(order):
            if p == c.dst:
                r[:, j] |= fanout(c.conn, lo, hi, hw) > 0
    return out


def partition(net, hw: Hardware, layout: str = "standard", max_rounds: int = 8) -> Partition:
    """Place every population of `net` on cores, chips and boards within the limits of `hw`."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r}; allowed: {', '.join(LAYOUTS)}")
    fits = {p: _fit(net, p, 0, spec.size, hw, layout) for p, spec in net.spec.populations.items()}
    for _ in range(max_rounds):
        reach = _reach(net, {p: [(a, b) for a, b, _, _ in s] for p, s in fits.items()}, hw)
        per_neuron = {p: r.sum(axis=1) for p, r in reach.items()}

        def fanout_of(p):
            return lambda lo, hi: int(per_neuron[p][lo:hi].sum()) if p in per_neuron else 0
        over = {p for p, s in fits.items()
                if any(fanout_of(p)(a, b) > hw.core.max_fanout_axons and b - a > 1 for a, b, _, _ in s)}
        if not over:
            break
        for p in over:
            fits[p] = [x for a, b, cost, ol in fits[p]
                       for x in _fit(net, p, a, b, hw, layout, fanout_of(p))]
    reach = _reach(net, {p: [(a, b) for a, b, _, _ in s] for p, s in fits.items()}, hw)
    per_neuron = {p: r.sum(axis=1) for p, r in reach.items()}
    cores, n = [], 0
    for p, s in fits.items():
        for lo, hi, (syn, words, fanin), ol in s:
            fo = int(per_neuron[p][lo:hi].sum()) if p in per_neuron else 0
            ol = ol or _ratio(hi - lo, words, fanin, fo, hw) > 1
            cores.append(Core(p, lo, hi, syn, words, fanin, fo, n, n // hw.chip.usable_cores_per_chip, ol))
            n += 1
    chips = -(-n // hw.chip.usable_cores_per_chip)
    return Partition(layout, tuple(cores), chips, -(-chips // hw.chip.chips_per_board))


def core_position(index: int, hw: Hardware) -> tuple[int, int, int]:
    """(chip, row, col) of a global core number in the assumed row-major mesh."""
    chip, k = divmod(index, hw.chip.usable_cores_per_chip)
    return chip, k // hw.chip.mesh_cols, k % hw.chip.mesh_cols


def hops(a: int, b: int, hw: Hardware) -> int:
    """Mesh hops between two cores: Manhattan distance, plus `chip_hop_cores` per chip crossed."""
    ca, ra, xa = core_position(a, hw)
    cb, rb, xb = core_position(b, hw)
    return abs(ra - rb) + abs(xa - xb) + abs(ca - cb) * hw.chip.chip_hop_cores
