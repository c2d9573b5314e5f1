"""The paper's spiking CNN (appendix, Classification) as a flax model of current-based LIF neurons.

input 1x40x40 -> conv 5x5/1 pad 2 (C1) -> pool 2x2/2 -> conv 3x3/1 pad 1 (C2) -> pool 2x2/2
-> dense 512 -> dense 4. Every conv/dense layer feeds current-based LIF neurons with Lava's
floating-point dynamics (u = u (1 - du) + a; v = v (1 - dv) + u; s = v > vth; v = 0 on a spike)
where du = (du_int + 1) / 4096 and dv = dv_int / 4096 come from the Loihi integers the deployed
network uses, so training sees the same decays. Pooling is a spike OR over each 2x2 window (max of
binary spikes), which the deployed network does exactly with memoryless LIF neurons (deploy.py).

Training is SLAYER-style: back-propagation through time of the LIF dynamics with the spike's
derivative replaced by a fast-sigmoid surrogate alpha / (1 + beta |v - vth| / vth)^2. Weights
are fake-quantised on the forward pass (straight-through) to what deploy.py will put on Loihi:
per layer scale s = round(254 / max|W|) (the threshold becomes vth_int = s), even integers in
-256..254 (Lava's 8-bit mixed-sign weights), so the float model is the deployed one up to the
fixed-point decay rounding.
The network has no synaptic delays in training: in a feed-forward chain Lava's one-step delay per
connection only shifts each layer's spike train by one step, so the deployed output is the
trained output delayed by the number of connections (deploy.LATENCY).
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp
from jax import lax

from neurojax.engine.config import rng

W_MAX = 254  # largest even 8-bit mixed-sign Loihi weight


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Sizes and LIF constants of the classifier ([model] in configs/classifier.toml)."""
    channels: tuple[int, int] = (8, 16)     # conv 1 and conv 2 output channels (paper: not given)
    hidden: int = dataclasses.field(default=512, metadata=rng(1, 4096))   # dense 1 (paper: 512)
    n_classes: int = dataclasses.field(default=4, metadata=rng(2, 64))
    size: int = dataclasses.field(default=40, metadata=rng(4, 1024))      # input side (paper: 40)
    du: int = dataclasses.field(default=4095, metadata=rng(0, 4095))      # Loihi du: 4095 = no current memory
    dv: int = dataclasses.field(default=512, metadata=rng(0, 4095))       # Loihi dv: v *= 3584/4096
    surrogate_alpha: float = dataclasses.field(default=1.0, metadata=rng(0.0, 100.0))
    surrogate_beta: float = dataclasses.field(default=3.0, metadata=rng(0.01, 100.0))
    quant_aware: bool = True
    out_init_gain: float = dataclasses.field(default=0.3, metadata=rng(0.0, 10.0))  # dense 2 init std x gain


@jax.custom_vjp
def _spike(x, alpha, beta):
    return (x > 0).astype(x.dtype)


def _spike_fwd(x, alpha, beta):
    return _spike(x, alpha, beta), (x, alpha, beta)


def _spike_bwd(res, g):
    x, alpha, beta = res
    return g * alpha / (1 + beta * jnp.abs(x)) ** 2, None, None


_spike.defvjp(_spike_fwd, _spike_bwd)


def spike(x: jax.Array, alpha: float = 1.0, beta: float = 3.0) -> jax.Array:
    """Heaviside(x) with the surrogate derivative alpha / (1 + beta |x|)^2 (fast sigmoid).

    Its heavy tail keeps gradients flowing to neurons far from threshold (SLAYER's exponential
    alpha exp(-beta |x|) let the output neurons fall silent for good in the first few updates).
    """
    return _spike(x, jnp.asarray(alpha, x.dtype), jnp.asarray(beta, x.dtype))


def layer_scale(w: jax.Array) -> jax.Array:
    """Per-layer Loihi scale s = max(round(254 / max|w|), 1): weight w -> w * s, vth 1.0 -> s."""
    return jnp.maximum(jnp.round(W_MAX / jnp.maximum(jnp.max(jnp.abs(w)), 1e-6)), 1.0)


def quantize_int(w: jax.Array, s: jax.Array) -> jax.Array:
    """Even integers in -256..254 nearest to w * s (Lava 8-bit mixed-sign effective weights)."""
    return jnp.clip(2 * jnp.round(w * s / 2), -256, W_MAX)


def fake_quant(w: jax.Array) -> jax.Array:
    """w rounded to its deployed grid (quantize_int / s), straight-through gradient."""
    s = lax.stop_gradient(layer_scale(w))
    return w + lax.stop_gradient(quantize_int(w, s) / s - w)


def lif_scan(a: jax.Array, du: float, dv: float, alpha: float, beta: float) -> jax.Array:
    """Float CUBA LIF over time (Lava floating_pt, vth = 1): a [T, ...] input current -> spikes [T, ...]."""
    def body(c, a_t):
        u, v = c
        u = u * (1 - du) + a_t
        v = v * (1 - dv) + u
        s = spike(v - 1.0, alpha, beta)
        v = v * (1 - lax.stop_gradient(s))
        return (u, v), s
    zeros = jnp.zeros(a.shape[1:], a.dtype)
    return lax.scan(body, (zeros, zeros), a)[1]


def or_pool(s: jax.Array) -> jax.Array:
    """2x2 stride-2 spike OR (max) over the last two axes."""
    *lead, h, w = s.shape
    return s.reshape(*lead, h // 2, 2, w // 2, 2).max(axis=(-3, -1))


class Layers(NamedTuple):
    """Spike trains of every layer, [B, T, ...] float 0/1."""
    c1: jax.Array
    p1: jax.Array
    c2: jax.Array
    p2: jax.Array
    fc1: jax.Array
    out: jax.Array


class SCNN(nn.Module):
    """Spiking CNN; weights in the deployed layout: conv [out, in, kh, kw] (NCHW), dense [post, pre]."""
    cfg: ModelConfig = ModelConfig()

    @nn.compact
    def __call__(self, x: jax.Array, all_layers: bool = False):
        """x float [B, T, 40, 40] (0/1 spikes) -> output spikes [B, T, n_classes] (or all `Layers`)."""
        cfg = self.cfg
        c1, c2 = cfg.channels
        n = cfg.size // 4
        init = nn.initializers.variance_scaling(2.0, "fan_in", "truncated_normal", in_axis=(1, 2, 3), out_axis=0)
        dinit = nn.initializers.variance_scaling(2.0, "fan_in", "truncated_normal", in_axis=1, out_axis=0)
        w1 = self.param("conv1", init, (c1, 1, 5, 5))
        w2 = self.param("conv2", init, (c2, c1, 3, 3))
        w3 = self.param("dense1", dinit, (cfg.hidden, c2 * n * n))
        oinit = nn.initializers.variance_scaling(2.0 * cfg.out_init_gain ** 2, "fan_in", "truncated_normal",
                                                 in_axis=1, out_axis=0)
        w4 = self.param("dense2", oinit, (cfg.n_classes, cfg.hidden))
        if cfg.quant_aware:
            w1, w2, w3, w4 = (fake_quant(w) for w in (w1, w2, w3, w4))
        du, dv = (cfg.du + 1) / 4096, cfg.dv / 4096
        lif = lambda a: jnp.moveaxis(lif_scan(jnp.moveaxis(a, 1, 0), du, dv, cfg.surrogate_alpha,  # noqa: E731
                                              cfg.surrogate_beta), 0, 1)
        B, T = x.shape[:2]

        def conv(s, w, pad):
            y = lax.conv_general_dilated(s.reshape((B * T,) + s.shape[2:]), w, (1, 1), [(pad, pad)] * 2,
                                         precision=lax.Precision.HIGHEST)
            return y.reshape((B, T) + y.shape[1:])

        s1 = lif(conv(x[:, :, None].astype(jnp.float32), w1, 2))
        p1 = or_pool(s1)
        s2 = lif(conv(p1, w2, 1))
        p2 = or_pool(s2)
        s3 = lif(jnp.einsum("btk,hk->bth", p2.reshape(B, T, -1), w3, precision=lax.Precision.HIGHEST))
        s4 = lif(jnp.einsum("bth,oh->bto", s3, w4, precision=lax.Precision.HIGHEST))
        return Layers(s1, p1, s2, p2, s3, s4) if all_layers else s4
