"""lava-dnf interaction kernels (SelectiveKernel, MultiPeakKernel), computed on the host in float64.

Conventions of lava-dnf 0.3: a width is a VARIANCE; the size per axis is ceil(2 * limit * width),
made odd; samples lie at linspace(-n/2, n/2, n); the Gaussian is scaled so its largest sample is the
amplitude. Kernels are built with scipy exactly as lava-dnf does, so truncation matches bit for bit.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import multivariate_normal


def kernel_shape(width, limit: float = 1.0) -> tuple[int, ...]:
    """Odd size ceil(2 * limit * width) per axis."""
    shape = []
    for w in np.atleast_1d(np.asarray(width, np.float64)):
        n = int(math.ceil(2 * limit * w))
        shape.append(n if n % 2 else n + 1)
    return tuple(shape)


def gaussian(shape: tuple[int, ...], amp: float, width) -> np.ndarray:
    """amp * N(x; 0, diag(width)) / max over the lava-dnf sample grid of `shape`."""
    width = np.broadcast_to(np.asarray(width, np.float64), (len(shape),))
    axes = [np.linspace(-n / 2, n / 2, n) for n in shape]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    pdf = multivariate_normal.pdf(grid, mean=np.zeros(len(shape)), cov=np.diag(width))
    return amp * pdf / pdf.max()


def selective_kernel(amp_exc: float, width_exc, global_inh: float = 0.0,
                     limit: float = 1.0) -> tuple[np.ndarray, float]:
    """SelectiveKernel: Gaussian excitation plus global inhibition; returns (kernel, padding value)."""
    if amp_exc < 0 or global_inh > 0:
        raise ValueError(f"selective kernel: need amp_exc >= 0 and global_inh <= 0, "
                         f"got {amp_exc}, {global_inh}")
    shape = kernel_shape(width_exc, limit)
    return gaussian(shape, amp_exc, width_exc) + global_inh, float(global_inh)


def multipeak_kernel(amp_exc: float, width_exc, amp_inh: float, width_inh,
                     limit: float = 1.0) -> tuple[np.ndarray, float]:
    """MultiPeakKernel: excitatory plus inhibitory Gaussian on the grid set by width_inh; padding 0."""
    if amp_exc < 0 or amp_inh > 0:
        raise ValueError(f"multipeak kernel: need amp_exc >= 0 and amp_inh <= 0, got {amp_exc}, {amp_inh}")
    shape = kernel_shape(width_inh, limit)
    return gaussian(shape, amp_exc, width_exc) + gaussian(shape, amp_inh, width_inh), 0.0
