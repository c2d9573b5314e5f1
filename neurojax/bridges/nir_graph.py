"""NIR graphs out (`to_nir`) and in (`from_nir`), with Loihi 2 registers kept in node metadata.

Export maps each population to a NIR `CubaLIF` whose forward-Euler dynamics at the step `dt` are
Lava's floating-point model of the same registers (docs/nir.md):
  I[t] = I + dt/tau_syn (w_in x - I)  with tau_syn = dt / du_f, w_in = 1 / du_f  -> u = u (1 - du_f) + x
  v[t] = v + dt/tau_mem (v_leak - v + r I)  with tau_mem = dt / dv_f, r = 1 / dv_f, v_leak = bias / dv_f
where du_f = (du + 1) / 4096, dv_f = dv / 4096, bias = bias_mant 2^bias_exp / 64; weights and
thresholds stay in Loihi's integer units. Every node also carries the exact integers (metadata
"loihi" / "neurojax"), which import prefers: a neurojax graph comes back register for register.
Import of any other graph derives the registers from the NIR parameters and scales each
population so its weights fit Loihi's 8 bits; the engine then quantises them with its own rule
(neurojax/engine/quantize.py) when the network is built.
"""
from __future__ import annotations

import dataclasses
from collections import defaultdict
from typing import Any

import numpy as np

from neurojax.engine.connections import AllToAll, BlockSum, Connection, Conv2d, Convolution, Dense, OneToOne, Sparse
from neurojax.engine.network import Connect, Network, NetworkSpec
from neurojax.engine.neurons.spec import NeuronSpec

DT = 1e-3             # seconds per Loihi step written into exported graphs (read back from their metadata)
NUMERICS = ("fixed", "float")
INSTALL = 'the NIR bridge needs the nir package: pip install "neurojax[nir]"'
REGISTERS = ("du", "dv", "vth", "bias_mant", "bias_exp", "u0", "v0")
W_FIT = 254           # largest even 8-bit mixed-sign weight: imported populations are scaled to it
SYNAPTIC_DELAY = ("every neurojax/Lava connection delays by one step; NIR edges carry none, so a "
                  "feed-forward graph's outputs come one step per connection later in neurojax")


def load_nir():
    """The `nir` package, or a ValueError naming the extra to install (the CLI prints it as one line)."""
    try:
        import nir
    except ImportError:
        raise ValueError(INSTALL) from None
    return nir


# ------------------------------------------------------------------------------------------ export
def _per_neuron(x, shape) -> np.ndarray:
    """A register (scalar, flat or shaped) as float64[shape]."""
    a = np.asarray(x, np.float64)
    return np.broadcast_to(a.reshape(shape) if a.ndim else a, shape).copy()


def _registers(spec: NeuronSpec) -> dict[str, Any]:
    """The Loihi registers of a population, as metadata (ints, or int arrays where per neuron)."""
    meta = {k: np.asarray(getattr(spec, k), np.int64) for k in REGISTERS}
    meta = {k: (int(v) if v.ndim == 0 else v) for k, v in meta.items()}
    return {"model": spec.model, "reset_interval": int(spec.reset_interval), "reset_offset": int(spec.reset_offset),
            "refractory_period": int(spec.refractory_period), **meta}


def _unexpressed_neuron(spec: NeuronSpec) -> list[str]:
    """What of a population's Loihi behaviour NIR's CubaLIF cannot state (kept in metadata instead)."""
    notes = []
    if spec.model == "reset":
        notes.append(f"LIFReset: u = v = 0 every {spec.reset_interval} steps (offset {spec.reset_offset})")
    if spec.model == "refractory":
        notes.append(f"LIFRefractory: v held at 0 for {spec.refractory_period} steps after a spike")
    if np.any(np.asarray(spec.u0)) or np.any(np.asarray(spec.v0)):
        notes.append("initial u / v (u0, v0) are not zero")
    if np.any(np.asarray(spec.dv) == 0):
        notes.append("dv = 0 (no voltage leak): written as tau_mem = r = inf" +
                     (", its bias is lost" if np.any(np.asarray(spec.bias_mant)) else ""))
    return notes


def _cuba_lif(nir, spec: NeuronSpec, dt: float, meta: dict):
    """The CubaLIF node equal (in float) to a Loihi population; see the module docstring."""
    shape = spec.shape
    du_f = (_per_neuron(spec.du, shape) + 1) / 4096
    dv_f = _per_neuron(spec.dv, shape) / 4096
    bias = _per_neuron(spec.bias_mant, shape) * np.exp2(_per_neuron(spec.bias_exp, shape)) / 64
    leaky = dv_f > 0
    safe = np.where(leaky, dv_f, 1.0)
    return nir.CubaLIF(tau_syn=dt / du_f, tau_mem=np.where(leaky, dt / safe, np.inf),
                       r=np.where(leaky, 1 / safe, np.inf), v_leak=np.where(leaky, bias / safe, 0.0),
                       v_threshold=_per_neuron(spec.vth, shape), v_reset=np.zeros(shape), w_in=1 / du_f,
                       metadata=meta)


def _is_pool(kernel: np.ndarray) -> bool:
    """Kernel [c, c, kh, kw] of ones from each channel onto itself only: a sum pool."""
    c, c2, kh, kw = kernel.shape
    return c == c2 and np.array_equal(kernel, np.eye(c, dtype=kernel.dtype)[:, :, None, None] * np.ones((kh, kw)))


def _weight_node(nir, c: Connection, meta: dict):
    """The NIR node of one bound connection with its effective (Loihi) weights, and what NIR misses of it."""
    notes = []
    if isinstance(c, OneToOne):
        w = np.broadcast_to(np.asarray(c.table().w, np.float64).reshape(-1), (int(np.prod(c.dst_shape)),))
        return nir.Scale(scale=w.reshape(c.dst_shape).copy(), metadata=meta), notes
    if isinstance(c, Conv2d):
        k = c.effective(c.kernel)
        if _is_pool(k):
            return nir.SumPool2d(kernel_size=np.array(k.shape[2:]), stride=np.array(c.stride),
                                 padding=np.array(c.padding), metadata=meta), notes
        return nir.Conv2d(input_shape=tuple(c.src_shape[1:]), weight=k.astype(np.float64), stride=tuple(c.stride),
                          padding=tuple(c.padding), dilation=1, groups=1, bias=np.zeros(k.shape[0]),
                          metadata=meta), notes
    if isinstance(c, Convolution):
        k, pad = c.effective_kernel()
        meta = {**meta, "neurojax": {**meta["neurojax"], "padding_value": int(pad)}}
        if pad:
            notes.append(f"lava-dnf padding value {int(pad)} on every pair outside the kernel window")
        return nir.Conv2d(input_shape=tuple(c.src_shape), weight=k[None, None].astype(np.float64), stride=1,
                          padding=tuple(n // 2 for n in k.shape), dilation=1, groups=1, bias=np.zeros(1),
                          metadata=meta), notes
    if isinstance(c, (Dense, Sparse, AllToAll, BlockSum)):
        return nir.Linear(weight=np.asarray(c.dense_matrix(), np.float64), metadata=meta), notes
    raise ValueError(f"connection type {type(c).__name__} has no NIR form here")


def to_nir(net: Network, outputs: tuple[str, ...] = (), dt: float = DT, input_shapes: dict | None = None,
           description: str = "", type_check: bool = True):
    """The built network `net` as a `nir.NIRGraph` with its Loihi registers in metadata.

    Args: outputs: populations that get a NIR Output node; dt: seconds per step (graph metadata);
      input_shapes: NIR shapes of the network inputs (default the engine's); type_check: let NIR check
      the shapes along every edge (off for networks that join differently shaped views of a field).
    Returns: nir.NIRGraph; metadata["neurojax"]["not_expressible"] names what NIR cannot state.
    """
    nir = load_nir()
    spec = net.spec
    nodes, edges, missing = {}, [], {}
    for name, shape in spec.inputs.items():
        nodes[name] = nir.Input(input_type={"input": np.array((input_shapes or {}).get(name, shape))})
    for name, pop in spec.populations.items():
        if np.any(np.asarray(pop.dv) == 0) and np.any(np.asarray(pop.bias_mant)):
            raise ValueError(f"population {name!r}: dv = 0 with a bias has no finite NIR CubaLIF form")
        nodes[name] = _cuba_lif(nir, pop, dt, {"loihi": _registers(pop)})
        if _unexpressed_neuron(pop):
            missing[name] = "; ".join(_unexpressed_neuron(pop))
    for cname, c in net.connections.items():
        meta = {"neurojax": {"connection": type(c.conn).__name__, "sign_mode": c.conn.mode(),
                             "num_weight_bits": c.conn.num_weight_bits, "weight_exp": c.conn.weight_exp,
                             "delay_steps": 1}}
        node, notes = _weight_node(nir, c.conn, meta)
        if notes:
            missing[cname] = "; ".join(notes)
        nodes[cname] = node
        src = c.src
        if isinstance(node, nir.Linear) and len(c.conn.src_shape) > 1:
            nodes[f"{cname}.flatten"] = nir.Flatten(input_type={"input": np.array(c.conn.src_shape)}, start_dim=0)
            edges.append((src, f"{cname}.flatten"))
            src = f"{cname}.flatten"
        edges += [(src, cname), (cname, c.dst)]
    for pop in outputs:
        nodes[f"{pop}.output"] = nir.Output(output_type={"output": np.array(spec.populations[pop].shape)})
        edges.append((pop, f"{pop}.output"))
    meta = {"neurojax": {"dt": float(dt), "time_unit": "s", "semantics": "Loihi 2 CUBA LIF (Lava 0.10 fixed_pt)",
                         "synaptic_delay": SYNAPTIC_DELAY, "description": description,
                         "not_expressible": missing, "shapes_checked": bool(type_check)}}
    return nir.NIRGraph(nodes=nodes, edges=edges, metadata=meta, type_check=type_check)


# ------------------------------------------------------------------------------------------ import
@dataclasses.dataclass(frozen=True)
class _Path:
    """One engine connection found in the graph: source -> (flatten)* -> at most one weight node -> neuron."""

    src: str
    weight: str | None
    dst: str


def _paths(nir, graph) -> tuple[list[_Path], list[str]]:
    """Every connection path between populations/inputs, and the populations feeding Output nodes."""
    succ = defaultdict(list)
    for a, b in graph.edges:
        succ[a].append(b)
    neurons = (nir.CubaLIF, nir.LIF, nir.IF)
    weights = (nir.Affine, nir.Linear, nir.Scale, nir.Conv2d, nir.SumPool2d)
    paths, outputs = [], []

    def walk(src: str, at: str, weight: str | None, depth: int) -> None:
        if depth > len(graph.nodes):
            raise ValueError(f"NIR graph: a loop of non-neuron nodes through {at!r}")
        for nxt in succ[at]:
            node = graph.nodes[nxt]
            if isinstance(node, neurons):
                paths.append(_Path(src, weight, nxt))
            elif isinstance(node, nir.Output):
                if weight is not None:
                    raise ValueError(f"NIR node {weight!r} feeds Output {nxt!r} directly; neurojax outputs spikes")
                outputs.append(src)
            elif isinstance(node, nir.Flatten):
                walk(src, nxt, weight, depth + 1)
            elif isinstance(node, weights):
                if weight is not None:
                    raise ValueError(f"NIR nodes {weight!r} -> {nxt!r}: two weight nodes in a row have no "
                                     f"neurojax connection; put a neuron between them")
                walk(src, nxt, nxt, depth + 1)
            else:
                raise ValueError(f"NIR node {nxt!r} of type {type(node).__name__}: neurojax imports CubaLIF, LIF, "
                                 f"IF, Affine, Linear, Scale, Conv2d, SumPool2d, Flatten, Input and Output")

    for name, node in graph.nodes.items():
        if isinstance(node, (nir.Input, *neurons)):
            walk(name, name, None, 0)
    return paths, outputs


class _Dynamics:
    """A neuron node's float dynamics in Loihi form: decays, input gain, bias, threshold (float64[shape])."""

    def __init__(self, nir, name: str, node, dt: float):
        thr = np.asarray(node.v_threshold, np.float64)
        shape = thr.shape
        one = np.ones(shape)
        if np.any(np.asarray(node.v_reset) != 0):
            raise ValueError(f"NIR node {name!r}: v_reset must be 0 (Loihi resets v to 0)")
        if isinstance(node, nir.CubaLIF):
            tm, r = np.asarray(node.tau_mem, np.float64) * one, np.asarray(node.r, np.float64) * one
            self.du_f = dt / (np.asarray(node.tau_syn, np.float64) * one)
            self.dv_f, vgain, self.bias = _leak(dt, tm, r, np.asarray(node.v_leak, np.float64) * one)
            self.gain = self.du_f * np.asarray(node.w_in, np.float64) * vgain
        elif isinstance(node, nir.LIF):
            tau, r = np.asarray(node.tau, np.float64) * one, np.asarray(node.r, np.float64) * one
            self.du_f = one
            self.dv_f, self.gain, self.bias = _leak(dt, tau, r, np.asarray(node.v_leak, np.float64) * one)
        else:  # IF: dv/dt = R I
            self.du_f, self.dv_f = one, 0 * one
            self.gain, self.bias = dt * np.asarray(node.r, np.float64) * one, 0 * one
        self.thr, self.shape, self.name = thr, shape, name

    def add_bias(self, b: np.ndarray, where: str) -> None:
        """A constant input (an Affine or Conv2d bias): on Loihi it can only be a bias of v, so u must not decay."""
        if not np.any(b):
            return
        if not np.allclose(self.du_f, 1.0):
            raise ValueError(f"NIR node {where!r}: a bias into {self.name!r}, whose synaptic current decays "
                             f"(tau_syn > dt), has no Loihi form (Loihi adds biases to v)")
        b = b.reshape(self.shape) if b.size == self.gain.size else np.broadcast_to(b, self.shape)
        self.bias = self.bias + self.gain * b


def _leak(dt, tau, r, v_leak):
    """Voltage decay fraction, input gain dt r / tau and bias dt v_leak / tau (tau = r = inf: no leak, gain 1)."""
    no_leak = np.isinf(tau)
    safe = np.where(no_leak, 1.0, tau)
    return (np.where(no_leak, 0.0, dt / safe), np.where(no_leak, 1.0, dt * r / safe),
            np.where(no_leak, 0.0, dt * v_leak / safe))


def _decay_registers(d: _Dynamics) -> tuple[np.ndarray, np.ndarray]:
    """du, dv: nearest Loihi 12-bit decays (du_f = (du + 1) / 4096, dv_f = dv / 4096)."""
    du = np.clip(np.round(4096 * d.du_f) - 1, 0, 4095).astype(np.int64)
    dv = np.clip(np.round(4096 * d.dv_f), 0, 4095).astype(np.int64)
    return du, dv


def _bias_registers(bias_units: np.ndarray, fixed: bool) -> tuple[np.ndarray, np.ndarray]:
    """bias_mant, bias_exp with bias_mant 2^bias_exp = bias_units (v in units of 1/64 weight, fixed point)."""
    if fixed:
        return np.round(bias_units).astype(np.int64), np.zeros(bias_units.shape, np.int64)
    mag = np.abs(bias_units)
    exp = np.where(mag > 0, np.clip(np.ceil(np.log2(np.maximum(mag, 1e-300) / ((1 << 22) - 1))), -23, 7), 0)
    return np.round(bias_units / np.exp2(exp)).astype(np.int64), exp.astype(np.int64)


def _scaled_weights(nir, node, gain: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The node's weights with each postsynaptic neuron's gain folded in, and its bias times nothing yet."""
    flat = gain.reshape(-1)
    if isinstance(node, (nir.Affine, nir.Linear)):
        w = np.asarray(node.weight, np.float64)
        bias = np.asarray(getattr(node, "bias", 0.0), np.float64)
        return w * flat[:, None], bias
    if isinstance(node, nir.Scale):
        return np.asarray(node.scale, np.float64).reshape(-1) * flat, np.zeros(())
    per_channel = gain.reshape(gain.shape[0], -1)
    if not np.allclose(per_channel, per_channel[:, :1]):
        raise ValueError(f"NIR node {where!r}: a convolution into neurons whose input gain varies within a channel")
    g = per_channel[:, 0]
    if isinstance(node, nir.SumPool2d):
        c, (kh, kw) = gain.shape[0], tuple(int(k) for k in node.kernel_size)
        return np.eye(c)[:, :, None, None] * np.ones((kh, kw)) * g[:, None, None, None], np.zeros(())
    bias = np.asarray(node.bias, np.float64)
    return np.asarray(node.weight, np.float64) * g[:, None, None, None], bias[:, None, None] * np.ones(gain.shape[1:])


def _connection(nir, node, w: np.ndarray, meta: dict) -> Connection:
    """The engine connection of a weight node with weights `w` (Lava's quantisation settings from metadata)."""
    kw = {k: meta[k] for k in ("num_weight_bits", "weight_exp") if k in meta}
    kw = {k: int(v) for k, v in kw.items()}
    if "sign_mode" in meta:
        kw["sign_mode"] = str(meta["sign_mode"])
    if isinstance(node, nir.Scale):
        return OneToOne(weight=w if np.ptp(w) else float(w[0]), **kw)
    if isinstance(node, (nir.Affine, nir.Linear)):
        return Dense(weights=w, **kw)
    if meta.get("connection") == "Convolution":
        return Convolution(kernel=w[0, 0], padding_value=float(meta.get("padding_value", 0)), **kw)
    stride = tuple(int(s) for s in np.broadcast_to(node.stride, (2,)))
    padding = tuple(int(p) for p in np.broadcast_to(node.padding, (2,)))
    if isinstance(node, nir.Conv2d):
        if np.any(np.asarray(node.dilation) != 1) or int(node.groups) != 1:
            raise ValueError("NIR Conv2d with dilation or groups has no neurojax Conv2d form")
    return Conv2d(kernel=w, stride=stride, padding=padding, **kw)


def _population(d: _Dynamics, meta: dict | None, scale: float, fixed: bool) -> NeuronSpec:
    """The NeuronSpec of a neuron node: its Loihi registers from metadata, else derived and scaled."""
    if meta:
        regs = {k: (np.asarray(meta[k]) if np.ndim(meta[k]) else int(meta[k])) for k in REGISTERS}
        return NeuronSpec(tuple(d.shape), regs["du"], regs["dv"], regs["vth"], regs["bias_mant"], regs["bias_exp"],
                          reset_interval=int(meta["reset_interval"]), reset_offset=int(meta["reset_offset"]),
                          refractory_period=int(meta["refractory_period"]), u0=regs["u0"], v0=regs["v0"],
                          model=str(meta["model"]))
    du, dv = _decay_registers(d)
    mant, exp = _bias_registers(d.bias * scale * 64, fixed)
    vth = np.round(d.thr * scale).astype(np.int64)
    return NeuronSpec(tuple(d.shape), du, dv, vth, mant, exp, model="lif")


def _scale(d: _Dynamics, incoming: list[np.ndarray], fixed: bool) -> float:
    """Per-population factor on weights, bias and threshold (the float dynamics are linear in it).

    Fixed: 1 where weights and thresholds are already Loihi integers, else max |w| -> 254 (8 bits).
    Float: 1 where thresholds are integers, else 1 / threshold (uniform thresholds only).
    """
    integral = np.allclose(d.thr, np.round(d.thr))
    if fixed:
        ints = all(np.allclose(w, np.round(w)) and np.abs(w).max(initial=0) <= 255 for w in incoming)
        if ints and integral:
            return 1.0
        top = max((np.abs(w).max(initial=0) for w in incoming), default=0.0)
        return W_FIT / top if top > 0 else 1.0
    if integral:
        return 1.0
    if np.ptp(d.thr):
        raise ValueError(f"NIR node {d.name!r}: thresholds that differ per neuron must be integers in float numerics")
    return 1.0 / float(d.thr.reshape(-1)[0])


def from_nir(graph, numerics: str = "fixed", dt: float | None = None) -> NetworkSpec:
    """A NetworkSpec the engine runs from a NIR graph (probes: the spikes of populations feeding Outputs).

    Args: graph: nir.NIRGraph (or a path to a .nir file); numerics: "fixed" (Loihi 2 bit-exact) or "float"
      (Lava floating_pt); dt: seconds per step (default the graph's metadata, else 1 ms).
    Nodes with neurojax metadata keep their exact registers and weight settings; other graphs are
    discretised with forward Euler at dt (module docstring). Raises ValueError on what has no Loihi form.
    """
    nir = load_nir()
    if numerics not in NUMERICS:
        raise ValueError(f"numerics {numerics!r}; allowed: {', '.join(NUMERICS)}")
    if not isinstance(graph, nir.NIRGraph):
        graph = nir.read(str(graph), type_check=False)
    gmeta = dict(graph.metadata or {}).get("neurojax", {})
    dt = float(dt or gmeta.get("dt", DT))
    fixed = numerics == "fixed"
    paths, outputs = _paths(nir, graph)
    neurons = {k: n for k, n in graph.nodes.items() if isinstance(n, (nir.CubaLIF, nir.LIF, nir.IF))}
    dyn = {k: _Dynamics(nir, k, n, dt) for k, n in neurons.items()}
    loihi = {k: dict(n.metadata.get("loihi", {})) if n.metadata else {} for k, n in neurons.items()}
    scaled = []
    for p in paths:
        d = dyn[p.dst]
        if p.weight is None:
            scaled.append((np.asarray(d.gain, np.float64).reshape(-1), np.zeros(()), None))
            continue
        node = graph.nodes[p.weight]
        gain = np.ones(d.shape) if loihi[p.dst] else d.gain
        w, bias = _scaled_weights(nir, node, gain, p.weight)
        if not loihi[p.dst]:
            d.add_bias(bias, p.weight)
        scaled.append((w, bias, node))
    scales = {k: 1.0 if loihi[k] else _scale(d, [w for p, (w, _, _) in zip(paths, scaled) if p.dst == k], fixed)
              for k, d in dyn.items()}
    pops = {k: _population(d, loihi[k], scales[k], fixed) for k, d in dyn.items()}
    conns = []
    for p, (w, _, node) in zip(paths, scaled):
        w = w * scales[p.dst]
        if node is None:
            conns.append(Connect(p.src, p.dst, OneToOne(weight=w if np.ptp(w) else float(w[0])), f"{p.src}->{p.dst}"))
            continue
        meta = dict(node.metadata.get("neurojax", {})) if node.metadata else {}
        conns.append(Connect(p.src, p.dst, _connection(nir, node, w, meta), p.weight))
    inputs = {k: tuple(int(s) for s in n.input_type["input"]) for k, n in graph.nodes.items()
              if isinstance(n, nir.Input)}
    return NetworkSpec(pops, tuple(conns), inputs=inputs, probes=tuple(f"{k}.s" for k in dict.fromkeys(outputs)),
                       numerics=numerics)
