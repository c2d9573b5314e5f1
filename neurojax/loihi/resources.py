"""Loihi resources of a built Network: neurons, stored synapses, synaptic-memory words and axons.

Storage follows what Lava compiles each connection to. Lava `Sparse` (and `OneToOne`, lava-dnf
`Convolution` expanded by the compiler to the full S^2 x S^2 sparse matrix, Conv2d when not shared)
stores only the non-zero effective weights: zeros left by quantisation are culled. Lava `Dense` (and
`AllToAll`) stores every pair, zeros included. `BlockSum` and `Conv2d` follow the preset's [mapping].

Synaptic-memory cost model (hardware.SynapseSpec): for every input axon with synapses on a core, its
synapses are stored in blocks of at most `block_synapses`; a block of n costs
ceil((n * bits + header_bits) / word_bits) words, bits = weight_bits (dense) or weight_bits +
sparse_index_bits (sparse). A 2560 -> 100 dense layer costs 2560 * (15 + 9) = 61440 words, the
lava-dl PilotNet log. Nothing here materialises a large matrix: Convolution and Conv2d counts come
from the kernel taps and the border geometry.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from neurojax.engine import connections as C
from neurojax.loihi.hardware import Hardware, SynapseSpec

LAYOUTS = ("standard", "shared")


def encoding(conn: C.Connection, hw: Hardware) -> str:
    """"dense" (all pairs stored, zeros included) or "sparse" (non-zeros only) for a bound connection."""
    if isinstance(conn, (C.Dense, C.AllToAll)):
        return "dense"
    if isinstance(conn, C.BlockSum):
        return hw.mapping.blocksum
    if isinstance(conn, C.Conv2d):
        return hw.mapping.conv2d
    return "sparse"


def is_shared(conn: C.Connection, layout: str) -> bool:
    """Whether the shared layout stores this connection as one kernel copy per core."""
    return layout == "shared" and isinstance(conn, (C.Convolution, C.Conv2d))


def _n(shape) -> int:
    return math.prod(shape)


def _mask(n: int, lo: int, hi: int) -> np.ndarray:
    m = np.zeros(n, np.int64)
    m[lo:hi] = 1
    return m


def _shifted(mask2d: np.ndarray, dy: int, dx: int, pad: tuple[int, int]) -> np.ndarray:
    """m[y - dy, x - dx] with zeros outside the field (|dy| <= pad[0], |dx| <= pad[1])."""
    S0, S1 = mask2d.shape
    p = np.pad(mask2d, ((pad[0], pad[0]), (pad[1], pad[1])))
    return p[pad[0] - dy:pad[0] - dy + S0, pad[1] - dx:pad[1] - dx + S1]


def _conv_fanout(conn: C.Convolution, lo: int, hi: int) -> np.ndarray:
    """Stored synapses per source pixel into destinations [lo, hi) of the expanded S^2 x S^2 matrix."""
    S0, S1 = conn.src_shape
    m = _mask(S0 * S1, lo, hi).reshape(S0, S1)
    k, pad = conn.effective_kernel()
    c0, c1 = conn.centre
    # W[dst, src] = K[src - dst + c]: source (y, x) reaches destination (y - dy, x - dx), dy = i - c0.
    out = np.zeros((S0, S1), np.int64)
    for i, j in conn.taps():
        out += _shifted(m, i - c0, j - c1, k.shape)
    if pad != 0:
        window = np.zeros((S0, S1), np.int64)
        for i, j in np.argwhere(np.ones(k.shape, bool)):
            window += _shifted(m, i - c0, j - c1, k.shape)
        out += (hi - lo) - window
    return out.reshape(-1)


def _conv2d_fanout(conn: C.Conv2d, lo: int, hi: int) -> np.ndarray:
    """Stored synapses per source (c, Y, X) into destinations [lo, hi) of flat (o, y, x)."""
    nz = (conn.effective(conn.kernel) != 0).astype(np.int64)
    O, Cin, kh, kw = nz.shape
    _, H, W = conn.src_shape
    _, Ho, Wo = conn.dst_shape
    m = _mask(O * Ho * Wo, lo, hi).reshape(O, Ho, Wo)
    out = np.zeros((Cin, H, W), np.int64)
    (s0, s1), (p0, p1) = conn.stride, conn.padding
    for ki in range(kh):
        Y = np.arange(Ho) * s0 + ki - p0
        vy = (Y >= 0) & (Y < H)
        for kj in range(kw):
            X = np.arange(Wo) * s1 + kj - p1
            vx = (X >= 0) & (X < W)
            per = np.einsum("oc,oyx->cyx", nz[:, :, ki, kj], m)[:, vy][:, :, vx]
            out[:, Y[vy][:, None], X[vx][None, :]] += per
    return out.reshape(-1)


def _blocksum_fanout(conn: C.BlockSum, lo: int, hi: int) -> np.ndarray:
    h, w = conn.dst_shape
    wt = np.asarray(conn.table().w)
    by, bx = wt.shape[:2]
    wt = np.broadcast_to(wt if wt.ndim == 4 else wt[:, :, None, None], (by, bx, h, w))
    m = _mask(h * w, lo, hi).reshape(h, w)
    per = (wt != 0) * m[None, None]                       # [by, bx, h, w] -> source (by, h, bx, w)
    return per.transpose(0, 2, 1, 3).reshape(-1).astype(np.int64)


def fanout(conn: C.Connection, lo: int, hi: int, hw: Hardware) -> np.ndarray:
    """int64[n_src]: synapses stored from each source axon into flat destinations [lo, hi).

    Dense encodings store every pair (hi - lo per source); sparse ones only effective non-zeros.
    """
    n_src, n_dst = _n(conn.src_shape), _n(conn.dst_shape)
    if not 0 <= lo < hi <= n_dst:
        raise ValueError(f"destination range [{lo}, {hi}) outside 0..{n_dst}")
    if encoding(conn, hw) == "dense":
        return np.full(n_src, hi - lo, np.int64)
    if isinstance(conn, C.Convolution):
        return _conv_fanout(conn, lo, hi)
    if isinstance(conn, C.Conv2d):
        return _conv2d_fanout(conn, lo, hi)
    if isinstance(conn, C.BlockSum):
        return _blocksum_fanout(conn, lo, hi)
    if isinstance(conn, C.OneToOne):
        w = np.broadcast_to(np.asarray(conn.table().w), (n_dst,))
        return ((w != 0) * _mask(n_dst, lo, hi)).astype(np.int64)
    if isinstance(conn, C.Sparse):
        return (conn.dense_matrix()[lo:hi] != 0).sum(axis=0).astype(np.int64)
    raise ValueError(f"no Loihi resource model for connection type {type(conn).__name__}")


def block_words(n: np.ndarray, bits: int, syn: SynapseSpec) -> np.ndarray:
    """Words to store n synapses of one input axon: full blocks plus one partial block."""
    n = np.asarray(n, np.int64)
    full, rem = np.divmod(n, syn.block_synapses)
    per_full = -(-(syn.block_synapses * bits + syn.header_bits) // syn.word_bits)
    partial = -(-(rem * bits + syn.header_bits) // syn.word_bits)
    return full * per_full + np.where(rem > 0, partial, 0)


def _shared_kernel_synapses(conn: C.Connection, lo: int, hi: int) -> int:
    """Weights in the one kernel copy a core holds for the destinations [lo, hi)."""
    if isinstance(conn, C.Convolution):
        return len(conn.taps()) + int(conn.effective_kernel()[1] != 0)
    O, Cin, kh, kw = np.shape(conn.kernel)
    per_out = _n(conn.dst_shape) // O
    nz = conn.effective(conn.kernel) != 0
    return int(nz[lo // per_out:(hi - 1) // per_out + 1].sum())


def slice_cost(conn: C.Connection, lo: int, hi: int, hw: Hardware, layout: str = "standard"
               ) -> tuple[int, int, int]:
    """(stored synapses, synaptic-memory words, input axons) of `conn` on a core holding [lo, hi).

    Shared layout, Convolution/Conv2d only: one kernel copy per core (Loihi 2 convolutional
    synapse encoding) plus `axon_words` routing words per input axon; synapses count the copy.
    """
    f = fanout(conn, lo, hi, hw)
    axons = int(np.count_nonzero(f))
    syn = hw.synapse
    if is_shared(conn, layout):
        k = _shared_kernel_synapses(conn, lo, hi)
        words = int(block_words(k, syn.weight_bits, syn)) + axons * syn.axon_words
        return k, words, axons
    bits = syn.weight_bits + (syn.sparse_index_bits if encoding(conn, hw) == "sparse" else 0)
    return int(f.sum()), int(block_words(f, bits, syn).sum()), axons


class ConnResources(NamedTuple):
    name: str
    src: str
    dst: str
    kind: str          # connection class name
    encoding: str      # "dense" (zeros stored) or "sparse" (zeros culled)
    synapses: int      # stored synapses (the whole connection, standard layout)
    words: int         # synaptic-memory words if the destination sat on one core
    input_axons: int   # source neurons with at least one stored synapse


class PopResources(NamedTuple):
    name: str
    neurons: int
    synapses_in: int    # stored synapses of all incoming connections
    words_in: int
    input_axons: int    # sum over incoming connections
    output_axons: int   # sum over outgoing connections of neurons with a stored synapse


def connection_resources(net, hw: Hardware) -> dict[str, ConnResources]:
    """Resources of every connection of a built Network."""
    out = {}
    for name, c in net.connections.items():
        s, w, a = slice_cost(c.conn, 0, _n(c.conn.dst_shape), hw)
        out[name] = ConnResources(name, c.src, c.dst, type(c.conn).__name__, encoding(c.conn, hw), s, w, a)
    return out


def population_resources(net, hw: Hardware, conns: dict[str, ConnResources] | None = None
                         ) -> dict[str, PopResources]:
    """Resources of every population, summed over its incoming (synapses) and outgoing (axons) links."""
    conns = conns or connection_resources(net, hw)
    out = {}
    for name, pop in net.spec.populations.items():
        inc = [r for r in conns.values() if r.dst == name]
        outgoing = [r for r in conns.values() if r.src == name]
        out[name] = PopResources(name, pop.size, sum(r.synapses for r in inc), sum(r.words for r in inc),
                                 sum(r.input_axons for r in inc), sum(r.input_axons for r in outgoing))
    return out
