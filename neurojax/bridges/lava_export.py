"""Lava out: the classifier as a lava-dl netx HDF5 file, the pipeline's DNF/NSM part as a Lava process script.

netx (lava.lib.dl.netx.hdf5.Network) reads `layer/<i>/` groups with `type`, `shape` (C, H, W), `weight`
and a `neuron` group (`type` CUBA, `iDecay` = du + 1, `vDecay` = dv, `vThMant` = vth, `refDelay`,
`gradedSpike`); conv layers add inFeatures, outFeatures, kernelSize, stride, padding, dilation, groups.
Weights are Lava's effective integers, which Lava's own quantisation leaves unchanged in every sign mode.
The script is Python source using lava.proc.lif.process (LIF, LIFReset, LIFRefractory), lava.proc.dense
and lava.proc.sparse with the exact integer registers, its weight matrices in a companion .npz.
"""
from __future__ import annotations

import pprint
from pathlib import Path

import numpy as np

from neurojax.bridges import networks
from neurojax.engine.connections import Conv2d, Convolution, Dense, OneToOne
from neurojax.engine.network import Network
from neurojax.engine.neurons.spec import NeuronSpec

NETX = "classifier.net"
SCRIPT = "pipeline_lava.py"
SCRIPT_WEIGHTS = "pipeline_lava_weights.npz"
OUTPUTS = {"classifier": (NETX,), "pipeline": (NETX, SCRIPT, SCRIPT_WEIGHTS)}
CLASSIFIER_PREFIX = "cls_"
DENSE_MAX = 1 << 16  # matrices up to this many entries are Lava Dense, larger ones Sparse
LAVA_CLASS = {"lif": "LIF", "reset": "LIFReset", "refractory": "LIFRefractory"}


def _h5py():
    try:
        import h5py
    except ImportError:
        raise ValueError('the Lava export needs h5py: pip install "neurojax[nir]" (or pip install h5py)') from None
    return h5py


# ---------------------------------------------------------------------------------------- netx
def _neuron(pop: NeuronSpec) -> dict:
    """netx neuron description of a population (its registers must be the same for every neuron)."""
    regs = {k: np.unique(np.asarray(getattr(pop, k))) for k in ("du", "dv", "vth", "bias_mant")}
    if any(v.size != 1 for v in regs.values()) or regs["bias_mant"][0] != 0 or pop.model != "lif":
        raise ValueError("netx describes a layer by one plain CUBA neuron without bias")
    return {"type": "CUBA", "iDecay": int(regs["du"][0]) + 1, "vDecay": int(regs["dv"][0]),
            "vThMant": int(regs["vth"][0]), "refDelay": 1, "gradedSpike": False}


def _chain(net: Network, start: str) -> list:
    """The bound connections of a feed-forward chain from `start`, in order."""
    out, at = [], start
    while True:
        nxt = [c for c in net.connections.values() if c.src == at]
        if not nxt:
            return out
        if len(nxt) > 1:
            raise ValueError(f"netx holds a chain of layers; {at!r} feeds {len(nxt)} connections")
        out.append(nxt[0])
        at = nxt[0].dst


def netx_layers(net: Network, input_name: str) -> list[dict]:
    """The netx layer descriptions of a feed-forward network fed by `input_name` (a relay first)."""
    chain = _chain(net, input_name)
    pops = net.spec.populations
    first = chain[0]
    if not isinstance(first.conn, OneToOne):
        raise ValueError("netx's input layer is a relay: the chain must start with a one-to-one connection")
    # netx drives the input layer by a bias 2 w x - w + b (<< 6): w = b = 1 spikes exactly where x = 1
    layers = [{"type": "input", "shape": np.array(pops[first.dst].shape), "neuron": _neuron(pops[first.dst]),
               "weight": 1, "bias": 1}]
    for c in chain[1:]:
        conn, dst = c.conn, pops[c.dst]
        if isinstance(conn, Conv2d):
            k = conn.effective(conn.kernel)
            layers.append({"type": "conv", "shape": np.array(dst.shape), "neuron": _neuron(dst),
                           "weight": k.astype(np.int32), "inFeatures": k.shape[1], "outFeatures": k.shape[0],
                           "kernelSize": np.array(k.shape[2:]), "stride": np.array(conn.stride),
                           "padding": np.array(conn.padding), "dilation": np.array([1, 1]), "groups": 1})
        elif isinstance(conn, Dense):
            if len(conn.src_shape) > 1:
                layers.append({"type": "flatten", "shape": np.array([int(np.prod(conn.src_shape))])})
            w = conn.dense_matrix().astype(np.int32)
            layers.append({"type": "dense", "shape": np.array(dst.shape), "neuron": _neuron(dst), "weight": w,
                           "inFeatures": w.shape[1], "outFeatures": w.shape[0]})
        else:
            raise ValueError(f"connection {c.name!r} ({type(conn).__name__}) has no netx layer")
    return layers


def _write_group(group, items: dict, h5py) -> None:
    for k, v in items.items():
        if isinstance(v, dict):
            _write_group(group.create_group(k), v, h5py)
        elif isinstance(v, str):
            group.create_dataset(k, data=v, dtype=h5py.string_dtype())
        else:
            group.create_dataset(k, data=v)


def write_netx(path: str | Path, layers: list[dict], description: str) -> Path:
    """Write netx `layers` to an HDF5 file at `path` (attributes: what wrote it and the step semantics)."""
    h5py = _h5py()
    path = Path(path)
    with h5py.File(path, "w") as f:
        f.attrs["generator"] = "neurojax export-lava"
        f.attrs["description"] = description
        f.attrs["semantics"] = "Loihi 2 CUBA LIF, Lava 0.10 fixed_pt; weights are effective 8-bit integers"
        group = f.create_group("layer")
        for i, layer in enumerate(layers):
            _write_group(group.create_group(str(i)), layer, h5py)
    return path


# -------------------------------------------------------------------------------------- script
def _sparse_parts(conn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, values) of a connection's effective [post, pre] matrix without forming it densely."""
    n_post, n_pre = int(np.prod(conn.dst_shape)), int(np.prod(conn.src_shape))
    if isinstance(conn, OneToOne):
        w = np.broadcast_to(np.asarray(conn.table().w).reshape(-1), (n_post,))
        i = np.flatnonzero(w)
        return i, i, w[i]
    if isinstance(conn, Convolution):
        k, pad = conn.effective_kernel()
        if pad:
            raise ValueError("a lava-dnf convolution with a padding value is a dense matrix; not exported")
        H, W = conn.src_shape
        c0, c1 = conn.centre
        yy, xx = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
        rows, cols, vals = [], [], []
        for i, j in conn.taps():
            sy, sx = yy + i - c0, xx + j - c1
            ok = (sy >= 0) & (sy < H) & (sx >= 0) & (sx < W)
            rows.append((yy * W + xx)[ok])
            cols.append((sy * W + sx)[ok])
            vals.append(np.full(int(ok.sum()), k[i, j]))
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    m = conn.dense_matrix()
    r, c = np.nonzero(m)
    return r, c, m[r, c]


def _neuron_call(name: str, pop: NeuronSpec, arrays: dict) -> str:
    """Source of one Lava LIF-family constructor with the population's exact registers."""
    args = {"shape": (pop.size,)}
    for lava, ours in (("u", "u0"), ("v", "v0"), ("du", "du"), ("dv", "dv"), ("vth", "vth"),
                       ("bias_mant", "bias_mant"), ("bias_exp", "bias_exp")):
        val = np.asarray(getattr(pop, ours))
        if val.ndim:
            arrays[f"{name}/{lava}"] = val.reshape(-1).astype(np.int32)
            args[lava] = f'W["{name}/{lava}"]'
        else:
            args[lava] = int(val)
    if pop.model == "reset":
        args |= {"reset_interval": int(pop.reset_interval), "reset_offset": int(pop.reset_offset)}
    if pop.model == "refractory":
        args["refractory_period"] = int(pop.refractory_period)
    body = ", ".join(f"{k}={v}" for k, v in args.items())
    return f'{LAVA_CLASS[pop.model]}({body}, name="{name}")'


def _connection_call(name: str, conn, arrays: dict) -> str:
    """Source of one Lava Dense or Sparse process with its effective weights stored in `arrays`."""
    n_post, n_pre = int(np.prod(conn.dst_shape)), int(np.prod(conn.src_shape))
    kw = f"weight_exp={conn.weight_exp}, num_weight_bits={conn.num_weight_bits}, name=\"{name}\""
    if n_post * n_pre <= DENSE_MAX and not isinstance(conn, Convolution):
        arrays[f"{name}/dense"] = np.asarray(conn.dense_matrix(), np.int32)
        return f'Dense(weights=W["{name}/dense"], {kw})'
    rows, cols, vals = _sparse_parts(conn)
    arrays[f"{name}/rows"], arrays[f"{name}/cols"] = rows.astype(np.int32), cols.astype(np.int32)
    arrays[f"{name}/vals"] = vals.astype(np.int32)
    arrays[f"{name}/shape"] = np.array([n_post, n_pre])
    return f'Sparse(weights=_csr(W, "{name}"), {kw})'


SCRIPT_HEAD = '''"""{doc}

Generated by `neurojax export-lava pipeline`: populations are flat (row-major), weights are Lava's effective
integers (their own quantisation leaves them unchanged), inputs are RingBuffer sources. The classifier is
{netx} (lava-dl netx); CLASSIFIER_LINKS names where it joins this part. Run: python {script} [steps]
Lava 0.10 has no fixed-point LIFRefractory: main() runs it in Lava's floating-point model, which reads the
integer registers as fractions, so that population is not Loihi-exact there (neurojax's own fixed-point
refractory neuron is docs/engine.md's design).
"""
import sys
from pathlib import Path

import numpy as np
import scipy.sparse
from lava.magma.core.run_conditions import RunSteps
from lava.magma.core.run_configs import Loihi2SimCfg
from lava.proc.dense.process import Dense
from lava.proc.io.source import RingBuffer
from lava.proc.lif.models import PyLifRefractoryModelFloat
from lava.proc.lif.process import LIF, LIFRefractory, LIFReset
from lava.proc.sparse.process import Sparse

W = np.load(Path(__file__).with_name("{weights}"))
INPUTS = {inputs}
CLASSIFIER_LINKS = {links}


def _csr(w, name):
    """The stored synapses of connection `name` as a scipy CSR matrix [post, pre]."""
    return scipy.sparse.csr_matrix((w[name + "/vals"], (w[name + "/rows"], w[name + "/cols"])),
                                   shape=tuple(w[name + "/shape"]))


def populations():
    """Every LIF-family process of this part, by population name."""
    return {{
{pops}
    }}


def connect(pops, sources):
    """Create the connection processes and wire sources / populations through them."""
    procs = {{}}
{conns}
    return procs


def main(steps=100):
    sources = {{k: RingBuffer(data=np.zeros((n, steps), dtype=np.int32)) for k, (n,) in INPUTS.items()}}
    pops = populations()
    connect(pops, sources)
    first = next(iter(pops.values()))
    first.run(condition=RunSteps(num_steps=steps), run_cfg=Loihi2SimCfg(
        select_tag="fixed_pt", exception_proc_model_map={{LIFRefractory: PyLifRefractoryModelFloat}}))
    print({{k: int(np.abs(p.v.get()).sum()) for k, p in pops.items()}})
    first.stop()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
'''


def lava_script(net: Network, skip_prefix: str = CLASSIFIER_PREFIX) -> tuple[str, dict[str, np.ndarray]]:
    """Source text of the Lava process script of `net` without the populations named `skip_prefix`...,
    and the weight arrays it loads. Returns (source, arrays)."""
    arrays: dict[str, np.ndarray] = {}
    pops = {k: p for k, p in net.spec.populations.items() if not k.startswith(skip_prefix)}
    pop_lines = [f'        "{k}": {_neuron_call(k, p, arrays)},' for k, p in pops.items()]
    conn_lines, links = [], []
    for name, c in net.connections.items():
        if c.src.startswith(skip_prefix) or c.dst.startswith(skip_prefix):
            if c.src.startswith(skip_prefix) != c.dst.startswith(skip_prefix):
                links.append((c.src, c.dst))
            continue
        src = f'sources["{c.src}"]' if c.src in net.spec.inputs else f'pops["{c.src}"]'
        conn_lines += [f'    procs["{name}"] = {_connection_call(name, c.conn, arrays)}',
                       f'    {src}.s_out.connect(procs["{name}"].s_in)',
                       f'    procs["{name}"].a_out.connect(pops["{c.dst}"].a_in)']
    inputs = {k: (int(np.prod(s)),) for k, s in net.spec.inputs.items()}
    src = SCRIPT_HEAD.format(doc="The paper pipeline's DNF, gate, circuit, NSM and actor part as Lava processes.",
                             netx=NETX, script=SCRIPT, weights=SCRIPT_WEIGHTS, inputs=pprint.pformat(inputs),
                             links=pprint.pformat(tuple(links)), pops="\n".join(pop_lines),
                             conns="\n".join(conn_lines))
    return src, arrays


def export(target: str, out: str | Path, config: str | None = None, overrides=()) -> list[Path]:
    """Write the Lava files of `target` ("classifier" or "pipeline") into folder `out`; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cls = networks.classifier()
    written = [write_netx(out / NETX, netx_layers(cls.net, "events"), cls.description)]
    if target == "pipeline":
        src, arrays = lava_script(networks.load(target, config, overrides).net)
        (out / SCRIPT).write_text(src)
        np.savez_compressed(out / SCRIPT_WEIGHTS, **arrays)
        written += [out / SCRIPT, out / SCRIPT_WEIGHTS]
    elif target != "classifier":
        raise ValueError(f"network {target!r}; allowed: {', '.join(OUTPUTS)}")
    return written
