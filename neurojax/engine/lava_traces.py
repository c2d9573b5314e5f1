"""Lava trace files (the golden `.npz` format): load, rebuild the network from metadata, compare.

A trace records u, v and spikes of one LIF population fed by a RingBuffer through Dense or Sparse,
or of an S x S lava-dnf field with its one-to-one input and kernel recurrence (format:
tests/golden/FORMAT.md). Everything needed to rebuild the network comes from the file's `meta`.
"""
from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine import kernels
from neurojax.engine.connections import Convolution, Dense, OneToOne, Sparse
from neurojax.engine.network import Connect, NetworkSpec, build, run
from neurojax.engine.neurons import float_lif
from neurojax.engine.neurons.spec import NeuronSpec

FLOAT_RTOL = 1e-9
_LIF_KEYS = ("u", "v", "s", "input_spikes", "weights", "meta")
_DNF_KEYS = ("u", "v", "s", "pattern", "meta")
_MODELS = {"lif": "lif", "reset": "reset", "refractory": "refractory"}


@dataclasses.dataclass(frozen=True)
class Check:
    """Outcome of one trace file."""

    path: str
    ok: bool
    message: str


class TraceError(ValueError):
    """The file is not a valid trace (missing key, bad metadata)."""


def _arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an .npz archive, never unpickling anything; TraceError for anything else."""
    if not zipfile.is_zipfile(path):
        raise TraceError(f"{path} is not a Lava trace file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except ValueError as err:  # numpy refuses an object array (loading it would run pickled code)
        why = "it holds Python objects, which are never loaded" if "pickle" in str(err) else "a damaged array"
        raise TraceError(f"{path} is not a Lava trace file ({why})") from None
    except (OSError, EOFError, zipfile.BadZipFile):
        raise TraceError(f"{path} is not a Lava trace file (a damaged .npz archive)") from None


def load(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read a trace file; returns (meta, arrays). Raises TraceError naming the file and key.

    Arrays are loaded with allow_pickle=False: a trace holds only numbers and a JSON string.
    """
    path = Path(path)
    arrays = _arrays(path)
    if "meta" not in arrays:
        raise TraceError(f"{path}: missing key 'meta'")
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as err:
        raise TraceError(f"{path}: meta is not JSON ({err})") from None
    kind = meta.get("cmd")
    keys = {"lif": _LIF_KEYS, "dnf": _DNF_KEYS}.get(kind)
    if keys is None:
        raise TraceError(f"{path}: meta['cmd'] = {kind!r}; expected 'lif' or 'dnf'")
    for k in keys:
        if k not in arrays:
            raise TraceError(f"{path}: missing key {k!r} for a {kind!r} trace")
    if meta.get("tag") not in ("fixed_pt", "floating_pt"):
        raise TraceError(f"{path}: meta['tag'] = {meta.get('tag')!r}; expected fixed_pt or floating_pt")
    return meta, arrays


def _get(meta: dict, key: str, path, default=None):
    if key in meta and meta[key] is not None:
        return meta[key]
    if default is not None:
        return default
    raise TraceError(f"{path}: meta has no {key!r}")


def _neuron(meta: dict, shape, path) -> NeuronSpec:
    model = _MODELS.get(meta.get("model", "lif"))
    if model is None:
        raise TraceError(f"{path}: meta['model'] = {meta.get('model')!r}; expected lif, reset or refractory")
    lp = meta.get("lava_params") or {}
    # float traces take du, dv, vth and bias from lava_params afterwards (_float_params)
    ints = meta if meta["tag"] == "fixed_pt" or not lp else {"du": 0, "dv": 0, "vth": 0}
    return NeuronSpec(
        tuple(shape), du=_get(ints, "du", path), dv=_get(ints, "dv", path), vth=_get(ints, "vth", path),
        bias_mant=np.asarray(_get(ints, "bias_mant", path, 0)), bias_exp=_get(ints, "bias_exp", path, 0),
        reset_interval=int(meta.get("reset_interval", 1)) if model == "reset" else 0,
        reset_offset=int(meta.get("reset_offset", 0)) if model == "reset" else 0,
        refractory_period=int(meta.get("refractory_period", 1)) if model == "refractory" else 0,
        u0=meta.get("u0", lp.get("u", 0)) if meta["tag"] == "fixed_pt" else 0,
        v0=meta.get("v0", lp.get("v", 0)) if meta["tag"] == "fixed_pt" else 0,
        model=model)


def network_for(meta: dict, arrays: dict, path="trace"):
    """The NetworkSpec, per-step inputs and params override that reproduce a trace."""
    numerics = "fixed" if meta["tag"] == "fixed_pt" else "float"
    dtype = jnp.float64 if numerics == "float" else jnp.float32
    T = int(arrays["u"].shape[0])
    if meta["cmd"] == "lif":
        x = np.asarray(arrays["input_spikes"])
        w = np.asarray(arrays["weights"])
        n, n_in = w.shape
        mode = meta.get("sign_mode")
        kind = {"dense": Dense, "sparse": Sparse}.get(meta.get("conn"))
        if kind is None:
            raise TraceError(f"{path}: meta['conn'] = {meta.get('conn')!r}; expected dense or sparse")
        conn = kind(weights=w, num_weight_bits=int(meta.get("num_weight_bits", 8)),
                    sign_mode=mode.lower() if mode else None)
        spec = NetworkSpec({"lif": _neuron(meta, (n,), path)}, (Connect("in", "lif", conn),),
                           inputs={"in": (n_in,)}, probes=("lif.u", "lif.v", "lif.s"),
                           numerics=numerics, float_dtype=dtype)
        cols = np.arange(T) % x.shape[1]  # RingBuffer emits column (t - 1) mod T_buf at step t
        return spec, {"in": x[:, cols].T}
    S = int(_get(meta, "size", path))
    lim = float(meta.get("limit", 1.0))
    if meta.get("kernel") == "selective":
        k, pad = kernels.selective_kernel(_get(meta, "amp_exc", path), _get(meta, "width_exc", path),
                                          meta.get("global_inh", 0.0), lim)
    elif meta.get("kernel") == "multipeak":
        k, pad = kernels.multipeak_kernel(_get(meta, "amp_exc", path), _get(meta, "width_exc", path),
                                          _get(meta, "amp_inh", path), _get(meta, "width_inh", path), lim)
    else:
        raise TraceError(f"{path}: meta['kernel'] = {meta.get('kernel')!r}; expected selective or multipeak")
    if numerics == "float" and meta.get("quantize_kernel"):
        k, pad = np.trunc(k), float(np.trunc(pad))
    conns = (Connect("pattern", "field", OneToOne(weight=float(_get(meta, "input_weight", path)))),
             Connect("field", "field", Convolution(kernel=k, padding_value=pad)))
    spec = NetworkSpec({"field": _neuron({**meta, "model": "lif"}, (S, S), path)}, conns,
                       inputs={"pattern": (S, S)}, probes=("field.u", "field.v", "field.s"),
                       numerics=numerics, float_dtype=dtype)
    return spec, {"pattern": np.broadcast_to(arrays["pattern"], (T, S, S))}


def _float_params(meta: dict, p: float_lif.FloatLIFParams) -> float_lif.FloatLIFParams:
    """Float parameters exactly as Lava received them (meta['lava_params'])."""
    lp = meta.get("lava_params") or {}
    f64 = lambda v, old: jnp.asarray(np.asarray(v, np.float64).reshape(old.shape) if np.ndim(v) else v,  # noqa: E731
                                     jnp.float64)
    return p._replace(**{k: f64(lp[src], getattr(p, k)) for k, src in
                         (("du", "du"), ("dv", "dv"), ("vth", "vth"), ("bias", "bias_mant")) if src in lp})


def simulate(meta: dict, arrays: dict, path="trace") -> dict[str, np.ndarray]:
    """Run neurojax on the trace's network; returns u, v, s as [T, ...] numpy arrays."""
    spec, inputs = network_for(meta, arrays, path)
    with jax.enable_x64(spec.numerics == "float"):
        net = build(spec)
        params, state = net.params, net.state
        pop = next(iter(spec.populations))
        if spec.numerics == "float":
            params = params._replace(neurons={pop: _float_params(meta, params.neurons[pop])})
            lp = meta.get("lava_params") or {}
            st = state.neurons[pop]
            state = state._replace(neurons={pop: st._replace(
                u=jnp.broadcast_to(jnp.asarray(lp.get("u", 0.0), jnp.float64), st.u.shape),
                v=jnp.broadcast_to(jnp.asarray(lp.get("v", 0.0), jnp.float64), st.v.shape))})
        _, out = jax.jit(lambda p, s, x: run(net, p, s, x))(params, state,
                                                            {k: jnp.asarray(v) for k, v in inputs.items()})
        return {var: np.asarray(out[f"{pop}.{var}"]) for var in ("u", "v", "s")}


def compare(meta: dict, arrays: dict, ours: dict[str, np.ndarray]) -> tuple[bool, str]:
    """Bit-identical u, v, s for fixed point; relative error <= 1e-9 (and identical spikes) for float."""
    T = arrays["u"].shape[0]
    fixed = meta["tag"] == "fixed_pt"
    notes = []
    ok = True
    for var in ("u", "v", "s"):
        ref = np.asarray(arrays[var]).reshape(T, -1)
        got = np.asarray(ours[var]).reshape(T, -1)
        if ref.shape != got.shape:
            return False, f"{var}: shape {got.shape} != reference {ref.shape}"
        if fixed or var == "s":
            bad = np.argwhere(ref.astype(np.int64) != got.astype(np.int64))
            if bad.size:
                ok = False
                t, i = bad[0]
                notes.append(f"{var} differs at step {t + 1} neuron {i}: {got[t, i]} != {ref[t, i]} "
                             f"({len(bad)} entries)")
        else:
            err = np.abs(got - ref) / np.maximum(np.abs(ref), 1e-12)
            err = np.where(np.abs(got - ref) <= 1e-12, 0.0, err)
            if err.max() > FLOAT_RTOL:
                ok = False
                t, i = np.unravel_index(err.argmax(), err.shape)
                notes.append(f"{var} relative error {err.max():.2e} at step {t + 1} neuron {i}")
    spikes = int(np.asarray(arrays["s"]).sum())
    what = "bit-identical" if fixed else f"rel err <= {FLOAT_RTOL:g}"
    return ok, (f"{T} steps, {spikes} spikes, u/v/s {what}" if ok else "; ".join(notes))


def verify(path: str | Path) -> Check:
    """Rebuild, run and compare one trace file."""
    try:
        meta, arrays = load(path)
        ours = simulate(meta, arrays, path)
        ok, msg = compare(meta, arrays, ours)
    except ValueError as err:
        return Check(str(path), False, f"error: {err}")
    return Check(str(path), ok, msg)
