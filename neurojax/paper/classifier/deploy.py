"""The trained classifier as a Loihi fixed-point network of the neurojax engine.

Quantisation (done once by `export`, stored in neurojax/data/classifier.npz):
- per layer a scale s = round(254 / max|W|); weights become the even integers 2 round(W s / 2)
  clipped to -256..254, which Lava's 8-bit mixed-sign Dense/Conv quantisation leaves unchanged
  (num_weight_bits 8, weight_exp 0); the threshold 1.0 becomes vth = s (Loihi compares v > vth << 6
  with u in units of 64 per weight unit, so the float and integer dynamics are the same up to
  the floor rounding of the decays);
- du, dv are the Loihi integers of the config (4095 and 512: u is the step's input, v *= 0.875 per step); no bias.
Pooling: each 2x2 stride-2 pool is a Conv2d with a fixed kernel (weight 1 from the 4 pixels of the
same channel) onto memoryless LIF neurons (du = dv = 4095, vth = 0): the neuron spikes exactly
when any of its 4 inputs spiked, the spike OR that training uses (scnn.or_pool).
Input: a relay population `<prefix>in` (1 x 40 x 40, memoryless, vth 0) receives the gated field
one-to-one with weight 1 (paper, weights table: gated region -> classifier 1) and spikes exactly
when its input spiked.

Layers and their one-step connection delays: source -> in -> c1 -> p1 -> c2 -> p2 -> fc1 -> out,
so output spikes at step t + LATENCY answer source spikes at step t (LATENCY = 7).
"""
from __future__ import annotations

import dataclasses
import json
import os
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.paper.classifier.scnn import ModelConfig, layer_scale, quantize_int
from neurojax.engine.connections import Conv2d, Dense, OneToOne
from neurojax.engine.network import Connect, NetworkSpec, build, run
from neurojax.engine.neurons.spec import LIF, NeuronSpec

LATENCY = 7  # connections from the source population to the output population
LAYERS = ("conv1", "conv2", "dense1", "dense2")
DEFAULT_PATH = Path(str(resources.files("neurojax") / "data" / "classifier.npz"))  # the shipped weights
RELAY = dict(du=4095, dv=4095, vth=0)  # memoryless: spikes iff this step's input > 0


class Weights(NamedTuple):
    """The deployed integer classifier (what classifier.npz holds)."""
    w: tuple             # int32 conv1 [C1,1,5,5], conv2 [C2,C1,3,3], dense1 [H, C2*10*10], dense2 [4, H]
    vth: tuple           # int per layer (= the scale s of that layer)
    model: ModelConfig   # sizes, du, dv
    meta: dict           # training command, seed, epochs, accuracies


class Deployed(NamedTuple):
    """Populations and connections to add to a pipeline NetworkSpec."""
    populations: dict[str, NeuronSpec]
    connections: tuple[Connect, ...]
    input: str           # relay population fed by the source (1 x 40 x 40)
    output: str          # output population (4,), neuron k = class SOCKETS[k]
    latency: int         # steps from source spikes to output spikes


def quantize_layers(params: dict, names) -> tuple[tuple, tuple]:
    """Per-layer deployed integers of float weights params[name]: (int32 weights, thresholds = scales s)."""
    ws, vths = [], []
    for name in names:
        w = jnp.asarray(params[name])
        s = layer_scale(w)
        ws.append(np.asarray(quantize_int(w, s), np.int32))
        vths.append(int(s))
    return tuple(ws), tuple(vths)


def save_npz(path: str | Path, layers: dict, vth, **fields) -> None:
    """Write even integer weights `layers` (name -> array) halved into int8 as `<name>_half`, the thresholds
    and `fields`, compressed; written aside, then renamed: an interrupted save never leaves half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"{n}_half": (np.asarray(w) // 2).astype(np.int8) for n, w in layers.items()}
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, vth=np.asarray(vth, np.int32), **fields, **arrays)
    os.replace(tmp, path)


def load_layers(z, names) -> tuple[tuple, tuple]:
    """(int32 weights, int thresholds) of an npz written by `save_npz`."""
    return tuple(z[f"{n}_half"].astype(np.int32) * 2 for n in names), tuple(int(v) for v in z["vth"])


def export(params, model_cfg: ModelConfig, meta: dict | None = None) -> Weights:
    """Quantise trained flax params into the deployed integer `Weights`."""
    ws, vths = quantize_layers(params["params"], LAYERS)
    return Weights(ws, vths, model_cfg, dict(meta or {}))


def save(weights: Weights, path: str | Path) -> None:
    """Write `weights` as a compressed npz (weights halved into int8: they are all even)."""
    save_npz(path, dict(zip(LAYERS, weights.w)), weights.vth,
             model=json.dumps(dataclasses.asdict(weights.model)), meta=json.dumps(weights.meta))


def load_weights(path: str | Path | None = None) -> Weights:
    """Load the shipped (or given) classifier.npz; raises FileNotFoundError if absent."""
    path = Path(path) if path else DEFAULT_PATH
    if not path.is_file():
        raise FileNotFoundError(f"classifier weights {path} not found; run `neurojax train-classifier --out {path}`")
    z = np.load(path)
    m = json.loads(str(z["model"]))
    m["channels"] = tuple(m["channels"])
    ws, vth = load_layers(z, LAYERS)
    return Weights(ws, vth, ModelConfig(**m), json.loads(str(z["meta"])))


def retime(weights: Weights, du: int) -> Weights:
    """`weights` with the synaptic current decay `du` (Loihi integer), thresholds scaled so that a
    constant input drives each layer to the same voltage relative to threshold as before.

    The current settles at a / du_f (du_f = (du + 1) / 4096), so v / vth is unchanged when vth scales
    with du_f_old / du_f_new. A shorter current memory (du = 4095: u is this step's input) makes the
    classifier forget a view within a step of the next one instead of ~30 steps later.
    """
    f = (weights.model.du + 1) / (du + 1)
    vth = tuple(max(1, int(round(v * f))) for v in weights.vth)
    return weights._replace(vth=vth, model=dataclasses.replace(weights.model, du=du))


def float_params(weights: Weights) -> dict:
    """flax params of the float SCNN equal to the deployed network (w / s, threshold 1)."""
    return {"params": {n: jnp.asarray(w / s, jnp.float32) for n, w, s in zip(LAYERS, weights.w, weights.vth)}}


def _pool_kernel(c: int) -> np.ndarray:
    return np.eye(c, dtype=np.int32)[:, :, None, None] * np.ones((1, 1, 2, 2), np.int32)


def load_deployed(input_name: str = "gated", prefix: str = "cls_", weights: Weights | str | Path | None = None,
                  input_weight: int = 1) -> Deployed:
    """Classifier populations and connections fed by `input_name` (40x40 spikes, any shape of 1600).

    Args: input_name: the population (or network input) holding the gated 40x40 field;
      prefix: prefix of the added population names; weights: Weights or an npz path (default the
      shipped neurojax/data/classifier.npz); input_weight: source -> relay weight (paper: 1).
    Returns: Deployed(populations, connections, input=prefix+'in', output=prefix+'out', latency=7).
    """
    wt = weights if isinstance(weights, Weights) else load_weights(weights)
    m = wt.model
    c1, c2 = m.channels
    n, h = m.size, m.size // 2
    lif = dict(du=m.du, dv=m.dv)
    P = lambda k: prefix + k  # noqa: E731
    pops = {
        P("in"): LIF((1, n, n), **RELAY),
        P("c1"): LIF((c1, n, n), vth=wt.vth[0], **lif),
        P("p1"): LIF((c1, h, h), **RELAY),
        P("c2"): LIF((c2, h, h), vth=wt.vth[1], **lif),
        P("p2"): LIF((c2, h // 2, h // 2), **RELAY),
        P("fc1"): LIF((m.hidden,), vth=wt.vth[2], **lif),
        P("out"): LIF((m.n_classes,), vth=wt.vth[3], **lif),
    }
    w1, w2, w3, w4 = wt.w
    conns = (
        Connect(input_name, P("in"), OneToOne(weight=input_weight)),
        Connect(P("in"), P("c1"), Conv2d(kernel=w1, stride=(1, 1), padding=(2, 2), sign_mode="mixed")),
        Connect(P("c1"), P("p1"), Conv2d(kernel=_pool_kernel(c1), stride=(2, 2), padding=(0, 0))),
        Connect(P("p1"), P("c2"), Conv2d(kernel=w2, stride=(1, 1), padding=(1, 1), sign_mode="mixed")),
        Connect(P("c2"), P("p2"), Conv2d(kernel=_pool_kernel(c2), stride=(2, 2), padding=(0, 0))),
        Connect(P("p2"), P("fc1"), Dense(weights=w3, sign_mode="mixed")),
        Connect(P("fc1"), P("out"), Dense(weights=w4, sign_mode="mixed")),
    )
    return Deployed(pops, conns, P("in"), P("out"), LATENCY)


def standalone_spec(weights: Weights | str | Path | None = None, probes=("cls_out.s",)) -> NetworkSpec:
    """A network of the classifier alone, fed by the external input 'events' (1600,)."""
    wt = weights if isinstance(weights, Weights) else load_weights(weights)
    d = load_deployed("events", "cls_", wt)
    return NetworkSpec(d.populations, d.connections, inputs={"events": (wt.model.size ** 2,)},
                       probes=tuple(probes), numerics="fixed")


@jax.jit
def _run_batch(net, events):
    """The classifier network on a batch of inputs [B, T', 1600] (one compile per built network)."""
    return jax.vmap(lambda ev: run(net, net.params, net.state, {"events": ev})[1])(events)


@lru_cache(maxsize=4)
def _built(path_key: str | None, probes: tuple):
    return build(standalone_spec(load_weights(path_key), probes))


def run_fixed(events: np.ndarray, path: str | Path | None = None, probes=("cls_out.s",)) -> dict:
    """Run the fixed network on events bool[B, T, 40, 40] for T + LATENCY steps; probes [B, T + 7, ...]."""
    ev = np.asarray(events, bool)
    B, T = ev.shape[:2]
    ev = np.concatenate([ev.reshape(B, T, -1), np.zeros((B, LATENCY, ev[0, 0].size), bool)], 1)
    net = _built(str(path) if path else None, tuple(probes))
    return {k: np.asarray(v) for k, v in _run_batch(net, jnp.asarray(ev)).items()}


def classify_batch(events: np.ndarray, path: str | Path | None = None, batch: int = 32):
    """Classify events bool[B, T, 40, 40] with the fixed network: (class int[B], counts int[B, 4]).

    The class is the output neuron with most spikes over the T + LATENCY steps (ties: lowest index).
    """
    ev = np.asarray(events, bool)
    counts = []
    for i in range(0, len(ev), batch):
        eb = ev[i:i + batch]
        pad = batch - len(eb)
        if pad:
            eb = np.concatenate([eb, np.zeros((pad,) + eb.shape[1:], bool)])
        counts.append(run_fixed(eb, path)["cls_out.s"].sum(axis=1)[:batch - pad])
    counts = np.concatenate(counts).astype(np.int64) if counts else np.zeros((0, 4), np.int64)
    return np.argmax(counts, axis=1), counts


def classify(events40: np.ndarray, path: str | Path | None = None) -> tuple[int, np.ndarray]:
    """Classify one gated sequence events40 bool[T, 40, 40]: (class index into SOCKETS, counts int[4])."""
    out = run_fixed(np.asarray(events40, bool)[None], path)["cls_out.s"][0]
    counts = out.sum(axis=0).astype(np.int64)
    return int(np.argmax(counts)), counts
