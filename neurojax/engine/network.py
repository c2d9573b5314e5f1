"""Networks: populations, external inputs, connections and probes -> params, state and one pure step.

`build(spec)` validates everything on the host (raising ValueError that names the population,
connection or field) and returns a `Network`: `step(params, state, inputs) -> (state, outputs)`
jits, scans over time and vmaps over trials (state) or parameter sets (params) unchanged.
Every connection delays by exactly one step, as in Lava: the activation at step t is computed from
the presynaptic spikes (or external inputs) of step t - 1, which the state carries.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from neurojax.engine import pytree
from neurojax.engine.connections import Connection
from neurojax.engine.neurons import float_lif, loihi_lif
from neurojax.engine.neurons.spec import NeuronSpec, reset_mode, validate

NUMERICS = ("fixed", "float")
PROBE_VARS = ("s", "u", "v")


@dataclasses.dataclass(frozen=True, eq=False)
class Connect:
    """A connection from population or input `src` to population `dst`."""

    src: str
    dst: str
    conn: Connection
    name: str | None = None  # default "src->dst"


@dataclasses.dataclass(frozen=True, eq=False)
class NetworkSpec:
    """What a network is made of; nothing here is traced."""

    populations: dict[str, NeuronSpec]
    connections: tuple[Connect, ...] = ()
    inputs: dict[str, tuple[int, ...]] = dataclasses.field(default_factory=dict)
    probes: tuple[str, ...] = ()    # "population.var", var in s, u, v
    numerics: str = "fixed"         # "fixed" (Loihi 2 bit-exact) or "float" (Lava floating_pt)
    float_dtype: Any = jnp.float32  # float numerics only; float64 needs jax x64 enabled


class NetParams(NamedTuple):
    neurons: dict[str, Any]      # population -> LIFParams / FloatLIFParams
    connections: dict[str, Any]  # connection name -> weight table


class NetState(NamedTuple):
    """Every array in its population's (or input's) shape: XLA then fuses a 2-D convolution into the
    neuron update it feeds without flat-index arithmetic (3.5x faster on the CPU than flat arrays)."""

    t: Array                     # int32, steps done so far (Lava's time_step of the last step)
    neurons: dict[str, Any]      # population -> LIFState / FloatLIFState
    spikes: dict[str, Array]     # population -> bool[*shape], spikes of the last step
    inputs: dict[str, Array]     # input -> last step's input, delivered at this step


@pytree.dataclass(data=("params", "state"))
@dataclasses.dataclass(frozen=True, eq=False)
class Network:
    """A built network: the pure `step`, its initial params and state, and the bound spec.

    A pytree: params and state are its leaves, the spec and bound connections its static part, so a
    network passes through `jax.jit`, `vmap` and `lax.scan` as an ordinary argument.
    """

    spec: NetworkSpec
    connections: dict[str, Connect]  # bound connections by name
    params: NetParams
    state: NetState

    def step(self, params: NetParams, state: NetState, inputs: dict[str, Array]) -> tuple[NetState, dict]:
        return _step(self, params, state, inputs)

    def probe(self, probes: tuple[str, ...]) -> "Network":
        """The same network with other probes ("population.var", var in s, u, v); nothing is rebuilt."""
        _check_probes(self.spec, probes)
        return dataclasses.replace(self, spec=dataclasses.replace(self.spec, probes=tuple(probes)))

    def shape(self, name: str) -> tuple[int, ...]:
        """Shape of a population or input."""
        if name in self.spec.populations:
            return self.spec.populations[name].shape
        return tuple(self.spec.inputs[name])


def _acc_dtype(spec: NetworkSpec):
    return jnp.int32 if spec.numerics == "fixed" else spec.float_dtype


def _model(numerics: str):
    return loihi_lif if numerics == "fixed" else float_lif


def _check_probes(spec: NetworkSpec, probes) -> None:
    for probe in probes:
        pop, _, var = probe.partition(".")
        if pop not in spec.populations or var not in PROBE_VARS:
            raise ValueError(f"probe {probe!r}: expected 'population.var' with a population among "
                             f"{', '.join(spec.populations)} and var in {', '.join(PROBE_VARS)}")


def build(spec: NetworkSpec) -> Network:
    """Validate `spec` and return the built network (raises ValueError before anything is traced)."""
    if spec.numerics not in NUMERICS:
        raise ValueError(f"network numerics {spec.numerics!r}; allowed: {', '.join(NUMERICS)}")
    if not spec.populations:
        raise ValueError("network has no populations")
    clash = set(spec.populations) & set(spec.inputs)
    if clash:
        raise ValueError(f"names used for both a population and an input: {sorted(clash)}")
    for name, pop in spec.populations.items():
        if not isinstance(pop, NeuronSpec):
            raise ValueError(f"population {name!r}: expected a NeuronSpec (LIF, LIFReset, LIFRefractory)")
        validate(name, pop)
    shapes = {**{k: p.shape for k, p in spec.populations.items()},
              **{k: tuple(v) for k, v in spec.inputs.items()}}
    bound: dict[str, Connect] = {}
    for c in spec.connections:
        name = c.name or f"{c.src}->{c.dst}"
        if name in bound:
            raise ValueError(f"connection {name!r} is declared twice; give one of them a name")
        if c.src not in shapes:
            raise ValueError(f"connection {name!r}: unknown source {c.src!r}; known: {', '.join(shapes)}")
        if c.dst not in spec.populations:
            raise ValueError(f"connection {name!r}: unknown destination population {c.dst!r}; "
                             f"known: {', '.join(spec.populations)}")
        conn = c.conn.bind(f"connection {name!r}", shapes[c.src], shapes[c.dst],
                           spec.numerics, spec.float_dtype)
        bound[name] = Connect(c.src, c.dst, conn, name)
    _check_probes(spec, spec.probes)
    model = _model(spec.numerics)
    extra = () if spec.numerics == "fixed" else (spec.float_dtype,)
    params = NetParams({k: model.params(p, *extra) for k, p in spec.populations.items()},
                       {k: c.conn.table() for k, c in bound.items()})
    state = NetState(
        jnp.zeros((), jnp.int32),
        {k: model.init(p, *extra) for k, p in spec.populations.items()},
        {k: jnp.zeros(p.shape, bool) for k, p in spec.populations.items()},
        {k: jnp.zeros(tuple(v), _acc_dtype(spec)) for k, v in spec.inputs.items()})
    return Network(spec, bound, params, state)


def _step(net: Network, params: NetParams, state: NetState, inputs: dict[str, Array]):
    spec = net.spec
    missing = set(spec.inputs) - set(inputs)
    if missing:
        raise ValueError(f"step: missing inputs {sorted(missing)}; the network declares {sorted(spec.inputs)}")
    t = state.t + 1
    acc_dtype = _acc_dtype(spec)
    a = {k: jnp.zeros(p.shape, acc_dtype) for k, p in spec.populations.items()}
    for name, c in net.connections.items():
        x = state.spikes[c.src] if c.src in state.spikes else state.inputs[c.src]
        out = c.conn.apply(params.connections[name], x.reshape(-1))
        a[c.dst] = a[c.dst] + out.astype(acc_dtype).reshape(a[c.dst].shape)
    model = _model(spec.numerics)
    neurons, spikes = {}, {}
    for k, pop in spec.populations.items():
        spikes[k], neurons[k] = model.step(params.neurons[k], state.neurons[k], a[k], t,
                                           resets=reset_mode(pop), refractory=pop.refractory_period > 0)
    new_inputs = {k: jnp.asarray(inputs[k]).reshape(shp).astype(acc_dtype) for k, shp in spec.inputs.items()}
    outputs = {}
    for probe in spec.probes:
        pop, _, var = probe.partition(".")
        val = spikes[pop] if var == "s" else getattr(neurons[pop], var)
        outputs[probe] = val.reshape(spec.populations[pop].shape)
    return NetState(t, neurons, spikes, new_inputs), outputs


def run(net: Network, params: NetParams, state: NetState, inputs: dict[str, Array],
        steps: int | None = None) -> tuple[NetState, dict]:
    """Scan `net.step` over time. inputs: name -> [T, *shape] per-step values. Returns final state and
    the probes stacked over time ([T, *shape] each)."""
    def body(s, x):
        return net.step(params, s, x)
    return jax.lax.scan(body, state, inputs, length=steps)


def pack_spikes(spikes: dict[str, Array], pops: tuple[str, ...]) -> Array:
    """uint8[nbytes]: the spikes of `pops`, flattened in that order, as bits (8x smaller to record)."""
    return jnp.packbits(jnp.concatenate([spikes[k].reshape(-1) for k in pops]))


def unpack_spikes(spec: NetworkSpec, pops: tuple[str, ...], packed: np.ndarray) -> dict[str, np.ndarray]:
    """uint8[..., nbytes] of `pack_spikes` -> population -> bool[..., *shape] (host numpy)."""
    shapes = [tuple(spec.populations[p].shape) for p in pops]
    sizes = [math.prod(s) for s in shapes]
    lead = packed.shape[:-1]
    bits = np.unpackbits(packed, axis=-1, count=sum(sizes)).view(bool)  # 0/1 bytes: a free view
    out, lo = {}, 0
    for p, n, shp in zip(pops, sizes, shapes):
        out[p] = bits[..., lo:lo + n].reshape(lead + shp)
        lo += n
    return out
