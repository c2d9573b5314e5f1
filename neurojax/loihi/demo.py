"""Built-in networks for the Loihi model: a paper-like pipeline demo and a PilotNet-like replica.

`demo_network` resembles the paper's pipeline (sections Data Capture to Orchestrating, appendix
tables) so `neurojax loihi` works before `neurojax.paper` exists: 80x80 host events -> 80x80
input field -> selective DNF (25x25 Gaussian kernel, no inhibition in the kernel) <-> one
intermediary LIF Reset neuron; memory DNF (multipeak 25x25); 80x80 select field; 40x40 gated field
by BlockSum of the quadrants; a Conv2d classifier 40x40 -> 5x5 conv -> pool -> 3x3 conv -> pool ->
512 -> 4 (channel counts are not in the paper: `channels`); matching and non-matching circuits, NSM
neurons and a 5-neuron visual-servoing actor. Weights only need the right structure (which pairs
are non-zero); the values are plausible, not tuned.

`pilotnet_network` approximates the lava-dl PilotNet LIF network (200x66x3 input, four strided
convolutions down to 64x4x10 = 2560, dense 100, 50, 10, 1) for calibrating against its measurement.
"""
from __future__ import annotations

import numpy as np

from neurojax.engine import connections as C
from neurojax.engine import kernels
from neurojax.engine.network import Connect, Network, NetworkSpec, build
from neurojax.engine.neurons import LIF, LIFRefractory, LIFReset


def _rand(rng: np.random.Generator, shape, scale: int = 40) -> np.ndarray:
    """Non-zero mixed-sign integer weights of the given shape (deterministic for a seeded rng)."""
    w = rng.integers(1, scale, size=shape) * rng.choice([-1, 1], size=shape)
    return w.astype(np.float64)


def _pool(channels: int, weight: float = 16.0) -> np.ndarray:
    """2x2 per-channel pooling kernel [c, c, 2, 2]: channel o only from channel o."""
    return np.eye(channels)[:, :, None, None] * np.full((2, 2), weight)


def demo_network(kernel: int = 25, channels: tuple[int, int] = (2, 4), seed: int = 0) -> Network:
    """Paper-like pipeline. kernel: 25 (paper widths) or 3 (small, fast); returns a built Network."""
    if kernel not in (3, 25):
        raise ValueError(f"demo kernel {kernel}; allowed: 3, 25")
    rng = np.random.default_rng(seed)
    S, G = 80, 40
    c1, c2 = channels
    if kernel == 25:
        sel_k, _ = kernels.selective_kernel(6, [12, 12])
        mem_k, _ = kernels.multipeak_kernel(13, [10, 10], -10, [12, 12])
    else:
        sel_k = np.array([[1, 3, 1], [3, 6, 3], [1, 3, 1]], float)
        mem_k = np.array([[-3, 2, -3], [2, 13, 2], [-3, 2, -3]], float)
    pops = {
        "input": LIF((S, S), du=4095, dv=4095, vth=1),
        "selective_dnf": LIF((S, S), du=809, dv=2047, vth=30),
        "intermediary": LIFReset(1, du=4095, dv=3300, vth=10),
        "memory_dnf": LIF((S, S), du=2000, dv=2000, vth=30),
        "select": LIFReset((S, S), du=1000, dv=3300, vth=3),
        "gated": LIF((G, G), du=300, dv=1000, vth=1),
        "cnn_input": LIF((1, G, G), du=4095, dv=4095, vth=1),
        "conv1": LIF((c1, G, G), vth=64),
        "pool1": LIF((c1, G // 2, G // 2), vth=32),
        "conv2": LIF((c2, G // 2, G // 2), vth=64),
        "pool2": LIF((c2, G // 4, G // 4), vth=32),
        "dense1": LIF(512, vth=64),
        "dense2": LIF(4, vth=64),
        "matching": LIFReset(4, du=4095, dv=3300, vth=3),
        "non_matching": LIFReset(4, du=4095, dv=3300, vth=3, bias_mant=1, bias_exp=7),
        "vs_actor": LIFReset(5, du=4095, dv=3300, vth=62),
        "eb1_intention": LIF(1, du=4095, dv=3300, vth=1, bias_mant=1, bias_exp=7),
        "eb1_cos": LIFReset(1, du=4095, dv=3300, vth=3),
        "eb1_cod": LIFRefractory(1, du=4095, dv=3300, vth=1, refractory_period=50),
        "precondition": LIF(1, du=1000, dv=1000, vth=1, bias_mant=1, bias_exp=7),
        "eb2_intention": LIF(1, du=1000, dv=1000, vth=1, bias_mant=1, bias_exp=7),
        "eb2_cos": LIFReset(1, du=4095, dv=3300, vth=3),
    }
    flat = c2 * (G // 4) ** 2
    conns = (
        Connect("events", "input", C.OneToOne(weight=64)),
        Connect("input", "selective_dnf", C.OneToOne(weight=20)),
        Connect("selective_dnf", "selective_dnf", C.Convolution(kernel=sel_k)),
        Connect("selective_dnf", "intermediary", C.AllToAll(weight=1)),
        Connect("intermediary", "selective_dnf", C.AllToAll(weight=-60)),
        Connect("selective_dnf", "memory_dnf", C.OneToOne(weight=20)),
        Connect("memory_dnf", "memory_dnf", C.Convolution(kernel=mem_k)),
        Connect("memory_dnf", "selective_dnf", C.OneToOne(weight=-20)),
        Connect("input", "select", C.OneToOne(weight=2)),
        Connect("selective_dnf", "select", C.OneToOne(weight=2)),
        Connect("select", "gated", C.BlockSum(weights=np.full((2, 2), 4.0))),
        Connect("gated", "cnn_input", C.OneToOne(weight=64)),
        Connect("cnn_input", "conv1", C.Conv2d(kernel=_rand(rng, (c1, 1, 5, 5)), padding=(2, 2))),
        Connect("conv1", "pool1", C.Conv2d(kernel=_pool(c1), stride=(2, 2))),
        Connect("pool1", "conv2", C.Conv2d(kernel=_rand(rng, (c2, c1, 3, 3)), padding=(1, 1))),
        Connect("conv2", "pool2", C.Conv2d(kernel=_pool(c2), stride=(2, 2))),
        Connect("pool2", "dense1", C.Dense(weights=_rand(rng, (512, flat)))),
        Connect("dense1", "dense2", C.Dense(weights=_rand(rng, (4, 512)))),
        Connect("dense2", "matching", C.OneToOne(weight=2)),
        Connect("dense2", "non_matching", C.OneToOne(weight=2)),
        Connect("user", "matching", C.OneToOne(weight=2)),
        Connect("user", "non_matching", C.OneToOne(weight=-2)),
        Connect("matching", "eb1_cos", C.AllToAll(weight=4)),
        Connect("non_matching", "eb1_cod", C.AllToAll(weight=4)),
        Connect("eb1_cod", "selective_dnf", C.AllToAll(weight=-100)),
        Connect("eb1_intention", "selective_dnf", C.AllToAll(weight=2)),
        Connect("eb1_cos", "eb1_intention", C.AllToAll(weight=-100)),
        Connect("eb1_cos", "precondition", C.AllToAll(weight=-100)),
        Connect("precondition", "eb2_intention", C.AllToAll(weight=-10)),
        Connect("selective_dnf", "vs_actor", C.Dense(weights=rng.integers(0, 3, (5, S * S)).astype(float))),
        Connect("eb2_intention", "vs_actor", C.AllToAll(weight=30)),
        Connect("eb2_intention", "eb2_cos", C.AllToAll(weight=1)),
        Connect("eb2_cos", "eb2_intention", C.AllToAll(weight=-100)),
    )
    return build(NetworkSpec(pops, conns, inputs={"events": (S, S), "user": (4,)}))


def pilotnet_network(seed: int = 0) -> Network:
    """PilotNet-like LIF network of lava-dl (layer sizes approximate; 2560 -> 100 as in its log)."""
    rng = np.random.default_rng(seed)
    layers = [("input", (3, 66, 200), None),
              ("conv1", (24, 32, 99), dict(k=(24, 3, 3, 3), stride=(2, 2))),
              ("conv2", (36, 15, 49), dict(k=(36, 24, 3, 3), stride=(2, 2))),
              ("conv3", (64, 7, 12), dict(k=(64, 36, 3, 3), stride=(2, 4))),
              ("conv4", (64, 4, 10), dict(k=(64, 64, 4, 3), stride=(1, 1)))]
    pops = {name: LIF(shape, vth=64) for name, shape, _ in layers}
    conns = [Connect("frame", "input", C.OneToOne(weight=64))]
    for (prev, _, _), (name, _, cfg) in zip(layers[:-1], layers[1:]):
        conns.append(Connect(prev, name, C.Conv2d(kernel=_rand(rng, cfg["k"]), stride=cfg["stride"])))
    sizes = [("fc1", 100), ("fc2", 50), ("fc3", 10), ("out", 1)]
    prev, n_prev = "conv4", 2560
    for name, n in sizes:
        pops[name] = LIF(n, vth=64)
        conns.append(Connect(prev, name, C.Dense(weights=_rand(rng, (n, n_prev)))))
        prev, n_prev = name, n
    return build(NetworkSpec(pops, tuple(conns), inputs={"frame": (3, 66, 200)}))
