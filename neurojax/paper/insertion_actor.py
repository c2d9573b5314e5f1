"""The spiking insertion actor: a population-coded spiking network (PopSAN-style) that moves the plug after contact.

Paper "Insertion": on the real robot a force-torque actor trained with spiking RL (PopSAN) searched
around the plug's impact point. Here each control step (20 ms) the actor sees
- the push of the force-torque sensor (N, `ArmObs.push_max`) and the tip target's xy offset from the
  impact point (mm; its distance and its direction), each encoded by `n_encode` neurons with
  receptive fields and a deterministic integrate-and-fire encoder over `steps` network steps
  (PopSAN's encoder);
- the target socket (the NSM's EB2 intention), one neuron per socket spiking every step;
and two hidden LIF layers drive one output population of `n_decode` neurons per action (outward,
counter-clockwise and vertical speed); their spike rates are decoded linearly and squashed to the
speed limits (`decode`).

Neurons are Loihi CUBA LIF with du = 4095 (u is this step's input) and dv = 0 (no leak), so the float
model trained here and the deployed fixed-point network are the same function: integer weights
w = q(W s), threshold s (`deploy`), v_int = 64 sum(w) against vth << 6. The network is reset every
control step and run for `steps` + LATENCY steps (one delay per connection); its output spikes of the
last `steps` steps answer the encoder's spikes. Weights: neurojax/data/insertion_actor.npz; training:
neurojax.experiments.insertion_training; docs/robot.md "Spiking insertion actor".
"""
from __future__ import annotations

import dataclasses
import json
from functools import lru_cache, partial
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.engine.config import rng
from neurojax.engine.connections import Dense
from neurojax.engine.network import Connect, NetworkSpec, build, run
from neurojax.engine.neurons.spec import LIF
from neurojax.paper.classifier import deploy
from neurojax.paper.classifier.scnn import layer_scale, quantize_int, spike

LATENCY = 3  # connections from the input to the output population: in -> h1 -> h2 -> out
LAYERS = ("w1", "w2", "w3")
N_SOCKETS = 4
DEFAULT_PATH = Path(str(resources.files("neurojax") / "data" / "insertion_actor.npz"))


@dataclasses.dataclass(frozen=True)
class ActorConfig:
    """Sizes, encoding ranges and action limits ([model] of configs/insertion_actor.toml)."""
    n_encode: int = dataclasses.field(default=10, metadata=rng(2, 256))   # neurons per observed value
    offset_range_mm: float = dataclasses.field(default=20.0, metadata=rng(1.0, 200.0))  # distance fields over 0..range
    push_range_n: float = dataclasses.field(default=12.0, metadata=rng(0.1, 1000.0))    # fields over 0..range
    field_width: float = dataclasses.field(default=1.0, metadata=rng(0.1, 10.0))  # field std / field spacing
    hidden: tuple[int, int] = (64, 64)
    n_decode: int = dataclasses.field(default=10, metadata=rng(1, 256))   # output neurons per action
    steps: int = dataclasses.field(default=5, metadata=rng(1, 64))        # network steps per control step
    speed_xy: float = dataclasses.field(default=10.0, metadata=rng(0.0, 100.0))  # mm/s, outward and turning limit
    speed_z: float = dataclasses.field(default=5.0, metadata=rng(0.0, 100.0))    # mm/s, |vz| limit
    surrogate_alpha: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))
    surrogate_beta: float = dataclasses.field(default=3.0, metadata=rng(0.01, 100.0))

    @property
    def n_in(self) -> int:
        return 3 * self.n_encode + N_SOCKETS

    @property
    def n_out(self) -> int:
        return 3 * self.n_decode


class Weights(NamedTuple):
    """The deployed actor: integer weights and thresholds of the network, float decoder (host)."""
    w: tuple             # int32 w1 [H1, n_in], w2 [H2, H1], w3 [n_out, H2]
    vth: tuple           # int per layer (= that layer's scale s)
    dec_w: np.ndarray    # f32 [3, n_decode] decoder weights (rates -> pre-squash action)
    dec_b: np.ndarray    # f32 [3]
    model: ActorConfig
    meta: dict           # training command, data, losses


# ------------------------------------------------------------------------------ encoding / decoding
def stimulus(cfg: ActorConfig, dxy_mm, push_n, target):
    """Receptive-field activations in [0, 1], f32[..., n_in]: the offset's distance and direction, the push, the target.

    Distance fields are gaussians over 0..`offset_range_mm`, direction fields von Mises bumps around
    the circle (so a search's turning is a smooth function of the direction), push fields gaussians
    over 0..`push_range_n`; the last 4 are the target's one-hot.
    """
    xp = jnp if isinstance(dxy_mm, jax.Array) else np
    n = cfg.n_encode
    d = xp.asarray(dxy_mm, xp.float32)
    f = xp.asarray(push_n, xp.float32)
    sq = (d ** 2).sum(-1)
    r = xp.sqrt(sq + 1e-12)
    far = sq > 1e-6  # the direction at the impact point itself is +x (and its gradient finite)
    th = xp.arctan2(xp.where(far, d[..., 1], 0.0), xp.where(far, d[..., 0], 1.0))
    mu_r = xp.linspace(0.0, cfg.offset_range_mm, n)
    mu_th = xp.arange(n, dtype=xp.float32) * (2 * np.pi / n)
    mu_f = xp.linspace(0.0, cfg.push_range_n, n)
    g = lambda x, mu, s: xp.exp(-0.5 * ((x[..., None] - mu) / s) ** 2)  # noqa: E731
    kappa = 1.0 / (cfg.field_width * 2 * np.pi / n) ** 2
    ang = xp.exp(kappa * (xp.cos(th[..., None] - mu_th) - 1.0))
    onehot = (xp.asarray(target)[..., None] == xp.arange(N_SOCKETS)).astype(xp.float32)
    return xp.concatenate([g(r, mu_r, cfg.field_width * (mu_r[1] - mu_r[0])), ang,
                           g(f, mu_f, cfg.field_width * (mu_f[1] - mu_f[0])), onehot], axis=-1).astype(xp.float32)


def encode(cfg: ActorConfig, a):
    """Deterministic IF encoding of activations a[..., n_in] over `steps`: spikes f32[..., steps, n_in].

    Each encoder neuron starts a control step at 0, adds a per step and spikes (subtracting 1) at 1,
    so it spikes floor(k a + 1e-6) times in the first k steps (the target neurons every step).
    """
    xp = jnp if isinstance(a, jax.Array) else np
    k = xp.arange(cfg.steps + 1, dtype=xp.float32)[:, None]
    c = xp.floor(k * xp.asarray(a, xp.float32)[..., None, :] + 1e-6)
    return (c[..., 1:, :] - c[..., :-1, :]).astype(xp.float32)


def direction(dxy_mm):
    """Unit vector of the offset from the impact point, [..., 2]; (1, 0) at the impact point itself."""
    xp = jnp if isinstance(dxy_mm, jax.Array) else np
    d = xp.asarray(dxy_mm, xp.float32)
    sq = (d ** 2).sum(-1, keepdims=True)
    far = sq > 1e-6
    return xp.where(far, d / xp.sqrt(xp.where(far, sq, 1.0)), xp.asarray([1.0, 0.0], xp.float32))


def decode(cfg: ActorConfig, rates, dec_w, dec_b, dxy_mm):
    """Output rates [..., 3 * n_decode] in [0, 1] -> tip velocity (vx, vy, vz), mm/s.

    Each action population's rates are decoded linearly and squashed to its limit: the outward and the
    counter-clockwise speed along the offset's direction (turned into x, y here: the actor works in
    the frame of its offset, so a search pattern is a function of the distance alone) and vz.
    """
    xp = jnp if isinstance(rates, jax.Array) else np
    r = rates.reshape(rates.shape[:-1] + (3, cfg.n_decode))
    pre = (r * dec_w).sum(-1) + dec_b
    lim = xp.asarray([cfg.speed_xy, cfg.speed_xy, cfg.speed_z], xp.float32)
    a = xp.tanh(pre) * lim
    u = direction(dxy_mm)
    t = xp.stack([-u[..., 1], u[..., 0]], -1)
    vxy = a[..., :1] * u + a[..., 1:2] * t
    return xp.concatenate([vxy, a[..., 2:]], -1)


# ------------------------------------------------------------------------------ float model (training)
def init_params(cfg: ActorConfig, key: jax.Array) -> dict:
    """He-initialised network weights ([post, pre]) and a decoder that starts near zero action."""
    h1, h2 = cfg.hidden
    k1, k2, k3 = jax.random.split(key, 3)
    he = lambda k, o, i, g=1.0: g * jax.random.normal(k, (o, i)) * jnp.sqrt(2.0 / i)  # noqa: E731
    return {"w1": he(k1, h1, cfg.n_in, 2.0), "w2": he(k2, h2, h1, 2.0), "w3": he(k3, cfg.n_out, h2, 2.0),
            "dec_w": jnp.zeros((3, cfg.n_decode)), "dec_b": jnp.zeros((3,))}


def _int_weights(w):
    """Deployed integer weights q = quantize_int(w s) as exact float values, straight-through gradient; and s."""
    s = jax.lax.stop_gradient(layer_scale(w))
    x = w * s
    return jax.lax.stop_gradient(quantize_int(x, 1.0)) + (x - jax.lax.stop_gradient(x)), s


def _if_layer(cfg: ActorConfig, x, vth):
    """Non-leaky IF over the steps axis (-2), reset to 0 (Loihi du 4095, dv 0): integer input sums x [..., T, n],
    spike when v > vth (exact in float32 below 2^24, so the fixed network spikes the same)."""
    def body(v, a):
        v = v + a
        s = spike((v - vth) / vth, cfg.surrogate_alpha, cfg.surrogate_beta)
        return v * (1 - jax.lax.stop_gradient(s)), s
    xt = jnp.moveaxis(x, -2, 0)
    return jnp.moveaxis(jax.lax.scan(body, jnp.zeros(xt.shape[1:], xt.dtype), xt)[1], 0, -2)


def rates(cfg: ActorConfig, params: dict, spikes_in):
    """Network on encoder spikes [..., T, n_in] -> output rates [..., n_out], with the deployed integer weights."""
    s = spikes_in
    for k in LAYERS:
        q, vth = _int_weights(params[k])
        s = _if_layer(cfg, jnp.matmul(s, q.T, precision=jax.lax.Precision.HIGHEST), vth)
    return s.mean(-2)


def act(cfg: ActorConfig, params: dict, dxy_mm, push_n, target):
    """The float actor: observations -> tip velocity (mm/s) [..., 3]."""
    r = rates(cfg, params, encode(cfg, stimulus(cfg, dxy_mm, push_n, target)))
    return decode(cfg, r, params["dec_w"], params["dec_b"], dxy_mm)


# ------------------------------------------------------------------------------ deployment
def export(params: dict, cfg: ActorConfig, meta: dict | None = None) -> Weights:
    """Quantise trained params into the deployed `Weights` (per-layer scale, even 8-bit weights)."""
    ws, vths = deploy.quantize_layers(params, LAYERS)
    return Weights(ws, vths, np.asarray(params["dec_w"], np.float32), np.asarray(params["dec_b"], np.float32),
                   cfg, dict(meta or {}))


def float_params(weights: Weights) -> dict:
    """Float params equal to the deployed network (w / s, threshold 1) and its decoder."""
    p = {k: jnp.asarray(w / s, jnp.float32) for k, w, s in zip(LAYERS, weights.w, weights.vth)}
    return {**p, "dec_w": jnp.asarray(weights.dec_w), "dec_b": jnp.asarray(weights.dec_b)}


def save(weights: Weights, path: str | Path) -> None:
    """Write `weights` as a compressed npz (network weights halved into int8: they are all even)."""
    deploy.save_npz(path, dict(zip(LAYERS, weights.w)), weights.vth, dec_w=weights.dec_w, dec_b=weights.dec_b,
                    model=json.dumps(dataclasses.asdict(weights.model)), meta=json.dumps(weights.meta))


def load_weights(path: str | Path | None = None) -> Weights:
    """Load the shipped (or given) insertion_actor.npz; FileNotFoundError names the training command."""
    path = Path(path) if path else DEFAULT_PATH
    if not path.is_file():
        raise FileNotFoundError(f"insertion actor weights {path} not found; run `neurojax train-insertion-actor`")
    z = np.load(path)
    m = json.loads(str(z["model"]))
    m["hidden"] = tuple(m["hidden"])
    ws, vth = deploy.load_layers(z, LAYERS)
    return Weights(ws, vth, z["dec_w"], z["dec_b"], ActorConfig(**m), json.loads(str(z["meta"])))


def network_spec(weights: Weights) -> NetworkSpec:
    """The actor alone in Loihi fixed point, fed by the external input 'obs' (encoder spikes, n_in)."""
    cfg = weights.model
    h1, h2 = cfg.hidden
    lif = dict(du=4095, dv=0)
    pops = {"ins_h1": LIF((h1,), vth=weights.vth[0], **lif), "ins_h2": LIF((h2,), vth=weights.vth[1], **lif),
            "ins_out": LIF((cfg.n_out,), vth=weights.vth[2], **lif)}
    conns = (Connect("obs", "ins_h1", Dense(weights=weights.w[0], sign_mode="mixed")),
             Connect("ins_h1", "ins_h2", Dense(weights=weights.w[1], sign_mode="mixed")),
             Connect("ins_h2", "ins_out", Dense(weights=weights.w[2], sign_mode="mixed")))
    return NetworkSpec(pops, conns, inputs={"obs": (cfg.n_in,)}, probes=("ins_out.s",), numerics="fixed")


def fixed_rates(net, spikes_in: jax.Array, steps: int) -> jax.Array:
    """Deployed network from its initial state on encoder spikes [T, n_in] -> output rates [n_out]."""
    pad = jnp.zeros((LATENCY,) + spikes_in.shape[1:], spikes_in.dtype)
    out = run(net, net.params, net.state, {"obs": jnp.concatenate([spikes_in, pad])})[1]["ins_out.s"]
    return out[LATENCY:].astype(jnp.float32).mean(0)


class Actor(NamedTuple):
    """A deployed actor ready for the host loop: `policy(actor, dxy_mm, push_n, target) -> v (m/s)`."""
    weights: Weights
    net: object


@lru_cache(maxsize=4)
def load_actor(path: str | None = None) -> Actor:
    """The fixed-point actor of `path` (default the shipped weights), built once per path."""
    w = load_weights(path)
    return Actor(w, build(network_spec(w)))


def policy(actor: Actor, dxy_mm, push_n, target: int) -> np.ndarray:
    """One control step of the fixed-point actor: tip velocity f64[3], m/s (world)."""
    cfg = actor.weights.model
    d = np.asarray(dxy_mm, np.float32)
    stim = jnp.asarray(stimulus(cfg, d, np.float32(push_n), np.int32(target)))
    v = _act_fixed(cfg)(actor.net, jnp.asarray(actor.weights.dec_w), jnp.asarray(actor.weights.dec_b), stim,
                        jnp.asarray(d))
    return np.asarray(v, np.float64) * 1e-3


def velocity(cfg: ActorConfig, net, dec_w, dec_b, dxy_mm, push_n, target) -> jax.Array:
    """The fixed-point actor's tip velocity (m/s, f32[3]) in JAX, so it runs inside a jitted step (the MJX
    closed loop's insertion phase); `policy` is the same network for the host loop."""
    d = jnp.asarray(dxy_mm, jnp.float32)
    stim = stimulus(cfg, d, jnp.asarray(push_n, jnp.float32), jnp.asarray(target, jnp.int32))
    return _velocity(cfg, net, dec_w, dec_b, stim, d) * 1e-3


def _velocity(cfg: ActorConfig, net, dec_w, dec_b, stim, dxy):
    """Network, decoder and stimulus -> tip velocity, mm/s."""
    return decode(cfg, fixed_rates(net, encode(cfg, stim), cfg.steps), dec_w, dec_b, dxy)


@lru_cache(maxsize=8)
def _act_fixed(cfg: ActorConfig):
    """The jitted fixed-point actor step of one config (network, decoder, stimulus) -> mm/s."""
    return jax.jit(partial(_velocity, cfg))
