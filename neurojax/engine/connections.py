"""Synaptic connections: dense, sparse, lava-dnf convolution, one-to-one, all-to-all, block sums, conv2d.

Each connection is a host-side spec. The network binds it to its populations' shapes and numerics
(`bind`), takes its weight `table()` (a pytree of arrays: a leaf of the network params, so it jits,
vmaps and can be swept) and calls `apply(table, x)` for the summed activation of the flat
postsynaptic population from flat presynaptic spikes. In fixed numerics tables hold Lava's
effective (quantised) weights and every sum is an exact integer. The one-step delay of every Lava
connection is the network's job (`network.py`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array, lax

from neurojax.engine import quantize as q

_EXACT_F32 = 1 << 24  # float32 sums of integers are exact below 2^24


def _size(shape) -> int:
    return math.prod(shape)


@dataclasses.dataclass(frozen=True, eq=False)
class Connection:
    """Settings shared by every connection: Lava's quantisation arguments and the bound context."""

    num_weight_bits: int = dataclasses.field(default=8, kw_only=True)
    weight_exp: int = dataclasses.field(default=0, kw_only=True)
    sign_mode: str | None = dataclasses.field(default=None, kw_only=True)  # None: decided as Lava does
    src_shape: tuple = dataclasses.field(default=(), kw_only=True)
    dst_shape: tuple = dataclasses.field(default=(), kw_only=True)
    numerics: str = dataclasses.field(default="fixed", kw_only=True)
    dtype: Any = dataclasses.field(default=jnp.float32, kw_only=True)  # float numerics only

    def bind(self, where: str, src_shape, dst_shape, numerics: str, dtype=jnp.float32) -> "Connection":
        """Check shapes and settings (raising ValueError naming `where`); return a bound copy."""
        q.validate_bits(where, self.num_weight_bits, self.weight_exp)
        if self.sign_mode is not None and self.sign_mode not in q.SIGN_MODES:
            raise ValueError(f"{where}: sign_mode {self.sign_mode!r}; allowed: {', '.join(q.SIGN_MODES)}")
        src_shape, dst_shape = tuple(src_shape), tuple(dst_shape)
        self._check(where, src_shape, dst_shape)
        return dataclasses.replace(self, src_shape=src_shape, dst_shape=dst_shape,
                                   numerics=numerics, dtype=dtype)

    @property
    def fixed(self) -> bool:
        return self.numerics == "fixed"

    def mode(self) -> str:
        """The sign mode Lava uses for this connection."""
        return self.sign_mode or q.sign_mode(self.sign_values())

    def effective(self, w) -> np.ndarray:
        """Effective weights of `w`: Lava's quantisation in fixed numerics, unchanged floats otherwise."""
        if self.fixed:
            return q.quantize(w, self.mode(), self.num_weight_bits)
        return np.asarray(w, np.float64)

    def finish(self, acc: Array) -> Array:
        """Cast an exact float32 sum back to int32 and apply weight_exp (fixed numerics)."""
        if not self.fixed:
            return acc
        acc = acc.astype(jnp.int32)
        return q.scale_activation(acc, self.weight_exp) if self.weight_exp else acc

    def spikes(self, x: Array, dtype=None) -> Array:
        return x.astype(dtype or (jnp.int32 if self.fixed else self.dtype))

    def _store(self, w: np.ndarray, exact_f32: bool = True) -> Array:
        """Device array of weights: float32 holding exact integers in fixed mode where sums allow."""
        if self.fixed:
            return jnp.asarray(w, jnp.float32 if exact_f32 else jnp.int32)
        return jnp.asarray(w, self.dtype)

    # per-connection -----------------------------------------------------------------------------
    def _check(self, where: str, src_shape: tuple, dst_shape: tuple) -> None:
        raise NotImplementedError

    def sign_values(self) -> np.ndarray:
        """The weight values Lava inspects to decide the sign mode."""
        raise NotImplementedError

    def table(self) -> Any:
        raise NotImplementedError

    def apply(self, table: Any, x: Array) -> Array:
        raise NotImplementedError

    def dense_matrix(self) -> np.ndarray:
        """The effective [n_post, n_pre] matrix (for checks and resource models; can be large)."""
        raise NotImplementedError


def _matvec(w: Array, x: Array) -> Array:
    if w.dtype == jnp.int32:
        return w @ x.astype(jnp.int32)
    return jnp.dot(w, x.astype(w.dtype), precision=lax.Precision.HIGHEST)


# --------------------------------------------------------------------------------------- dense
class DenseTable(NamedTuple):
    w: Array  # [n_post, n_pre]


@dataclasses.dataclass(frozen=True, eq=False)
class Dense(Connection):
    """All pairs with weights[post, pre] (Lava `Dense`: the sign mode is decided after truncation)."""

    weights: Any = None

    def _check(self, where, src_shape, dst_shape):
        w = np.asarray(self.weights)
        if w.shape != (_size(dst_shape), _size(src_shape)):
            raise ValueError(f"{where}: weights shape {w.shape}; expected (n_post, n_pre) = "
                             f"({_size(dst_shape)}, {_size(src_shape)})")

    def sign_values(self):
        return np.trunc(np.asarray(self.weights, np.float64))

    def table(self) -> DenseTable:
        w = self.effective(self.weights)
        return DenseTable(self._store(w, np.abs(w).sum(axis=1).max(initial=0) < _EXACT_F32))

    def apply(self, t: DenseTable, x: Array) -> Array:
        return self.finish(_matvec(t.w, x))

    def dense_matrix(self):
        return self.effective(self.weights)


# -------------------------------------------------------------------------------------- sparse
class SparseTable(NamedTuple):
    idx: Array  # int32[n_post, k]: presynaptic index of each stored synapse, rows padded with 0
    w: Array    # [n_post, k]: weight of each stored synapse, padding 0


@dataclasses.dataclass(frozen=True, eq=False)
class Sparse(Connection):
    """Stored synapses (Lava `Sparse`): weights[post, pre] with zeros absent, as padded rows.

    The sign mode is decided on the values as given, implicit zeros included, as Lava's Sparse does.
    Padded rows (a gather and a row sum) beat segment sums at batch 1 on the CPU and tie in batch
    (benchmarks/bench_engine.py), and they vmap without scatters.
    """

    weights: Any = None

    def _check(self, where, src_shape, dst_shape):
        Dense._check(self, where, src_shape, dst_shape)

    def sign_values(self):
        w = np.asarray(self.weights, np.float64)
        nz = w[w != 0]
        return np.append(nz, 0.0) if nz.size < w.size else nz

    def table(self) -> SparseTable:
        w = self.effective(self.weights)
        post, pre = np.nonzero(w)
        counts = np.bincount(post, minlength=w.shape[0])
        k = max(int(counts.max(initial=0)), 1)
        slot = np.arange(post.size) - np.repeat(np.cumsum(counts) - counts, counts)
        idx = np.zeros((w.shape[0], k), np.int32)
        val = np.zeros((w.shape[0], k), w.dtype)
        idx[post, slot], val[post, slot] = pre, w[post, pre]
        return SparseTable(jnp.asarray(idx), self._store(val, False) if self.fixed else jnp.asarray(val, self.dtype))

    def apply(self, t: SparseTable, x: Array) -> Array:
        return self.finish((t.w * self.spikes(x, t.w.dtype)[t.idx]).sum(axis=-1))

    def dense_matrix(self):
        return self.effective(self.weights)


# --------------------------------------------------------------------------------- convolution
class ConvTable(NamedTuple):
    w: Array    # [n_taps]: weight of each non-zero kernel tap
    pad: Array  # scalar: weight of every pair outside the kernel window (lava-dnf padding value)


@dataclasses.dataclass(frozen=True, eq=False)
class Convolution(Connection):
    """lava-dnf `Convolution` of a 2-D field onto itself-shaped field, BorderType.PADDED.

    W[dst, src] = K[src - dst + c] inside the kernel window (c = centre), else `padding_value`; no
    wrap-around. Computed as a sum of shifted copies of the spike image, one per non-zero tap: exact
    integers, and 100x faster on the CPU than lax.conv for a 25x25 kernel with 121 taps.
    """

    kernel: Any = None
    padding_value: float = 0.0

    def _check(self, where, src_shape, dst_shape):
        k = np.asarray(self.kernel)
        if len(src_shape) != 2 or src_shape != dst_shape:
            raise ValueError(f"{where}: Convolution needs equal 2-D source and destination shapes, "
                             f"got {src_shape} -> {dst_shape}")
        if k.ndim != 2 or k.shape[0] % 2 == 0 or k.shape[1] % 2 == 0:
            raise ValueError(f"{where}: kernel shape {k.shape} must be 2-D with odd sizes")

    @property
    def centre(self) -> tuple[int, int]:
        return tuple(n // 2 for n in np.shape(self.kernel))

    def _used(self) -> np.ndarray:
        """Kernel entries that occur in the S^2 x S^2 matrix (offsets within the field)."""
        k = np.asarray(self.kernel)
        c0, c1 = self.centre
        r = np.abs(np.arange(k.shape[0]) - c0) <= self.src_shape[0] - 1
        s = np.abs(np.arange(k.shape[1]) - c1) <= self.src_shape[1] - 1
        return r[:, None] & s[None, :]

    @property
    def has_pad(self) -> bool:
        return any(S - 1 > c for S, c in zip(self.src_shape, self.centre))

    def sign_values(self):
        vals = np.asarray(self.kernel, np.float64)[self._used()]
        return np.append(vals, self.padding_value) if self.has_pad else vals

    def effective_kernel(self) -> tuple[np.ndarray, float]:
        k = np.where(self._used(), self.effective(self.kernel), 0)
        pad = self.effective([self.padding_value])[0] if self.has_pad else 0
        return k, pad

    def taps(self) -> np.ndarray:
        """int[n_taps, 2] kernel positions of the non-zero effective taps (static structure)."""
        return np.argwhere(self.effective_kernel()[0] != 0)

    @property
    def uniform(self) -> bool:
        """Every kernel entry is used and carries one non-zero weight (a box, e.g. the gate's dilation):
        then the window sum of the spikes (`_box_sum`) replaces the per-tap adds, exactly in fixed point."""
        k = self.effective_kernel()[0]
        return bool(self._used().all() and k.flat[0] != 0 and (k == k.flat[0]).all())

    def table(self) -> ConvTable:
        k, pad = self.effective_kernel()
        dt = jnp.int32 if self.fixed else self.dtype
        taps = self.taps()
        return ConvTable(jnp.asarray(k[taps[:, 0], taps[:, 1]], dt), jnp.asarray(pad, dt))

    def apply(self, t: ConvTable, x: Array) -> Array:
        S0, S1 = self.src_shape
        c0, c1 = self.centre
        img = self.spikes(x).reshape(S0, S1)
        if self.uniform:
            acc = t.w[0] * self._box_sum(x)
        else:
            p = jnp.pad(img, ((c0, c0), (c1, c1)))
            # binary spikes in fixed point: w & -s (all bits set where a spike is) replaces the multiply,
            # 27% faster on the CPU
            masked = self.fixed and x.dtype == jnp.bool_
            src = -p if masked else p
            acc = jnp.zeros((S0, S1), img.dtype)
            for n, (i, j) in enumerate(self.taps()):
                tap = src[i:i + S0, j:j + S1]
                acc = acc + ((t.w[n] & tap) if masked else t.w[n] * tap)
        if self.has_pad and self.effective_kernel()[1] != 0:
            acc = acc + t.pad * (img.sum() - self._box_sum(x))
        acc = acc.reshape(-1)
        if self.fixed and self.weight_exp:
            acc = q.scale_activation(acc, self.weight_exp)
        return acc

    def _box_sum(self, x: Array) -> Array:
        """Spike count of each kernel window (clipped to the field): a window sum along the rows, then
        one along the columns of the transposed image (exact int32 in fixed point)."""
        S0, S1 = self.src_shape
        img = x.reshape(S0, S1).astype(jnp.int32 if self.fixed else self.dtype)
        if self.centre[0]:
            img = _window_sum(img, self.centre[0])
        if self.centre[1]:
            img = _window_sum(img.T, self.centre[1]).T
        return img

    def dense_matrix(self):
        S0, S1 = self.src_shape
        k, pad = self.effective_kernel()
        c0, c1 = self.centre
        dy = np.arange(S0)[None, :] - np.arange(S0)[:, None] + c0  # [dst, src]
        dx = np.arange(S1)[None, :] - np.arange(S1)[:, None] + c1
        inside = ((dy >= 0) & (dy < k.shape[0]))[:, None, :, None] & ((dx >= 0) & (dx < k.shape[1]))[None, :, None, :]
        vals = k[np.clip(dy, 0, k.shape[0] - 1)[:, None, :, None], np.clip(dx, 0, k.shape[1] - 1)[None, :, None, :]]
        return np.where(inside, vals, pad).reshape(S0 * S1, S0 * S1)


def _window_sum(x: Array, c: int) -> Array:
    """Sum of rows i - c .. i + c (zero outside) for each row i: a reduce_window, 2x faster on the CPU
    than a banded 0/1 matrix product (BENCHMARKS.md)."""
    c = min(c, x.shape[0] - 1)
    return lax.reduce_window(x, jnp.zeros((), x.dtype), lax.add, (2 * c + 1, 1), (1, 1), ((c, c), (0, 0)))


# ------------------------------------------------------------------------- one-to-one and full
class WeightTable(NamedTuple):
    w: Array  # scalar or [n]


@dataclasses.dataclass(frozen=True, eq=False)
class OneToOne(Connection):
    """Neuron i to neuron i with `weight` (scalar or per neuron): lava-dnf `Weights`."""

    weight: Any = 1

    def _check(self, where, src_shape, dst_shape):
        if _size(src_shape) != _size(dst_shape):
            raise ValueError(f"{where}: OneToOne needs equal sizes, got {src_shape} -> {dst_shape}")
        w = np.asarray(self.weight)
        if w.ndim and w.size != _size(dst_shape):
            raise ValueError(f"{where}: weight has {w.size} values; expected 1 or {_size(dst_shape)}")

    def sign_values(self):
        w = np.asarray(self.weight, np.float64).reshape(-1)
        return np.append(w, 0.0) if _size(self.dst_shape) > 1 else w

    def table(self) -> WeightTable:
        w = self.effective(np.asarray(self.weight).reshape(-1))
        w = w.reshape(-1) if np.ndim(self.weight) else w.reshape(())
        return WeightTable(jnp.asarray(w, jnp.int32 if self.fixed else self.dtype))

    def apply(self, t: WeightTable, x: Array) -> Array:
        return self.finish(t.w * self.spikes(x, t.w.dtype))

    def dense_matrix(self):
        return np.diag(np.broadcast_to(np.asarray(self.table().w), (_size(self.dst_shape),)))


@dataclasses.dataclass(frozen=True, eq=False)
class AllToAll(Connection):
    """Every source neuron to every destination neuron with one `weight` (all-to-one, one-to-all)."""

    weight: float = 1

    def _check(self, where, src_shape, dst_shape):
        if np.ndim(self.weight):
            raise ValueError(f"{where}: AllToAll weight must be a scalar")

    def sign_values(self):
        return np.asarray([self.weight], np.float64)

    def table(self) -> WeightTable:
        return WeightTable(jnp.asarray(self.effective([self.weight])[0], jnp.int32 if self.fixed else self.dtype))

    def apply(self, t: WeightTable, x: Array) -> Array:
        total = self.spikes(x, t.w.dtype).sum()
        return self.finish(jnp.broadcast_to(t.w * total, (_size(self.dst_shape),)))

    def dense_matrix(self):
        return np.full((_size(self.dst_shape), _size(self.src_shape)), np.asarray(self.table().w))


AllToOne = AllToAll
OneToAll = AllToAll


# ---------------------------------------------------------------------------------- block sums
@dataclasses.dataclass(frozen=True, eq=False)
class BlockSum(Connection):
    """Sum the blocks of a (by*h, bx*w) field onto an (h, w) field: dst[y, x] = sum_b W[b] src_b[y, x].

    `weights` is [by, bx] (one weight per block) or [by, bx, h, w] (per pixel): the paper's four
    quadrant matrices M_ij of the relational network are the 2 x 2 case onto a 40 x 40 field.
    """

    weights: Any = None

    def _check(self, where, src_shape, dst_shape):
        w = np.asarray(self.weights)
        if len(src_shape) != 2 or len(dst_shape) != 2 or w.ndim not in (2, 4):
            raise ValueError(f"{where}: BlockSum needs 2-D fields and weights [by, bx] or [by, bx, h, w]")
        by, bx = w.shape[:2]
        if src_shape != (by * dst_shape[0], bx * dst_shape[1]) or (w.ndim == 4 and w.shape[2:] != dst_shape):
            raise ValueError(f"{where}: weights {w.shape} do not tile {src_shape} into blocks of {dst_shape}")

    def sign_values(self):
        return np.append(np.asarray(self.weights, np.float64).reshape(-1), 0.0)

    def table(self) -> WeightTable:
        return WeightTable(jnp.asarray(self.effective(self.weights), jnp.int32 if self.fixed else self.dtype))

    def apply(self, t: WeightTable, x: Array) -> Array:
        h, w = self.dst_shape
        by, bx = t.w.shape[:2]
        blocks = self.spikes(x, t.w.dtype).reshape(by, h, bx, w).transpose(0, 2, 1, 3)
        wt = t.w if t.w.ndim == 4 else t.w[:, :, None, None]
        return self.finish((wt * blocks).sum(axis=(0, 1)).reshape(-1))

    def dense_matrix(self):
        h, w = self.dst_shape
        wt = np.asarray(self.table().w)
        by, bx = wt.shape[:2]
        wt = np.broadcast_to(wt if wt.ndim == 4 else wt[:, :, None, None], (by, bx, h, w))
        m = np.zeros((h, w, by, h, bx, w), wt.dtype)
        yy, xx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
        for i in range(by):
            for j in range(bx):
                m[yy, xx, i, yy, j, xx] = wt[i, j]
        return m.reshape(h * w, by * h * bx * w)


# -------------------------------------------------------------------------------------- conv2d
@dataclasses.dataclass(frozen=True, eq=False)
class Conv2d(Connection):
    """Multi-channel strided 2-D convolution (CNN layers, pooling): kernel [out, in, kh, kw].

    Source (in, H, W) -> destination (out, H', W') with zero padding; computed as one matrix product
    of the kernel [out, in kh kw] with the image patches [in kh kw, H' W'] (im2col), in float32 at
    highest precision, exact for integer weights while every sum stays below 2^24 (else int32).
    On the CPU 1.3-12x faster than lax.conv at the classifier's shapes (BENCHMARKS.md). A kernel whose
    output channels each read one input channel (pooling, a single input channel) is a weighted sum
    of strided slices instead (`_sliced_conv`, exact int32 in fixed point; pooling 5-10x faster on the CPU).
    """

    kernel: Any = None
    stride: tuple[int, int] = (1, 1)
    padding: tuple[int, int] = (0, 0)

    def out_shape(self, src_shape) -> tuple[int, int, int]:
        o, _, kh, kw = np.shape(self.kernel)
        _, H, W = src_shape
        return (o, (H + 2 * self.padding[0] - kh) // self.stride[0] + 1,
                (W + 2 * self.padding[1] - kw) // self.stride[1] + 1)

    def _check(self, where, src_shape, dst_shape):
        k = np.asarray(self.kernel)
        if k.ndim != 4 or len(src_shape) != 3 or k.shape[1] != src_shape[0]:
            raise ValueError(f"{where}: Conv2d needs kernel [out, in, kh, kw] and a (in, H, W) source; "
                             f"got kernel {k.shape}, source {src_shape}")
        if tuple(dst_shape) != self.out_shape(src_shape):
            raise ValueError(f"{where}: destination shape {dst_shape}; the convolution gives "
                             f"{self.out_shape(src_shape)}")

    def sign_values(self):
        return np.append(np.asarray(self.kernel, np.float64).reshape(-1), 0.0)

    def table(self) -> WeightTable:
        k = self.effective(self.kernel)
        return WeightTable(self._store(k, np.abs(k).sum(axis=(1, 2, 3)).max() < _EXACT_F32))

    def input_channels(self) -> np.ndarray | None:
        """The input channel each output channel reads, where each reads at most one (else None)."""
        used = self.effective(self.kernel).any(axis=(2, 3))  # [out, in]
        return used.argmax(axis=1) if (used.sum(axis=1) <= 1).all() else None

    def apply(self, t: WeightTable, x: Array) -> Array:
        o, i, kh, kw = t.w.shape
        img = x.reshape(self.src_shape)
        src = self.input_channels()
        if src is not None:
            dt = jnp.int32 if self.fixed else self.dtype
            acc = _sliced_conv(t.w.astype(dt), img.astype(dt), src, self.stride, self.padding)
            return self.finish(acc.reshape(-1))
        patches = _patches(img.astype(t.w.dtype), (kh, kw), self.stride, self.padding)
        return self.finish(_matvec(t.w.reshape(o, i * kh * kw), patches).reshape(-1))

    def dense_matrix(self):
        raise NotImplementedError("Conv2d has no dense form here; use its kernel")


def _sliced_conv(w: Array, img: Array, src: np.ndarray, stride, padding) -> Array:
    """[in, H, W] -> [out, H', W'] when output channel o reads input channel src[o] only: one strided
    slice of the padded image per kernel tap, weighted per output channel (no patch matrix)."""
    o, _, kh, kw = w.shape
    (sy, sx), (py, px) = stride, padding
    p = jnp.pad(img[src], ((0, 0), (py, py), (px, px)))
    ho, wo = (p.shape[1] - kh) // sy + 1, (p.shape[2] - kw) // sx + 1
    wk = w[np.arange(o), src]
    acc = jnp.zeros((o, ho, wo), w.dtype)
    for a in range(kh):
        for b in range(kw):
            tap = lax.slice(p, (0, a, b), (o, a + (ho - 1) * sy + 1, b + (wo - 1) * sx + 1), (1, sy, sx))
            acc = acc + wk[:, a, b, None, None] * tap
    return acc


def _patches(img: Array, kshape, stride, padding) -> Array:
    """im2col: [in, H, W] -> [in kh kw, H' W'], row (c, a, b) holding pixel (a, b) of every window."""
    (kh, kw), (sy, sx), (py, px) = kshape, stride, padding
    c = img.shape[0]
    p = jnp.pad(img, ((0, 0), (py, py), (px, px)))
    ho, wo = (p.shape[1] - kh) // sy + 1, (p.shape[2] - kw) // sx + 1
    taps = [lax.slice(p, (0, a, b), (c, a + (ho - 1) * sy + 1, b + (wo - 1) * sx + 1), (1, sy, sx))
            for a in range(kh) for b in range(kw)]
    return jnp.stack(taps, axis=1).reshape(c * kh * kw, ho * wo)
