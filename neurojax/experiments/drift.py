"""Event movies of a drifting scene, for checking that the selective peak follows its socket.

The closed loop moves the camera slowly (the actor's 10 mm/s is ~0.16 field px per step); shifting
home-pose event frames by a constant velocity after a start step reproduces that without physics.
"""
from __future__ import annotations

import numpy as np


def drift(events: np.ndarray, start: int, velocity: tuple[float, float]) -> np.ndarray:
    """bool[T, H, W]: frame t shifted by round(velocity * (t - start)) px (rows, cols) after `start`, zero fill."""
    out = np.zeros_like(events)
    T, H, W = events.shape
    for t in range(T):
        k = max(t - start, 0)
        dy, dx = (int(round(v * k)) for v in velocity)
        ys, yd = slice(max(-dy, 0), H - max(dy, 0)), slice(max(dy, 0), H - max(-dy, 0))
        xs, xd = slice(max(-dx, 0), W - max(dx, 0)), slice(max(dx, 0), W - max(-dx, 0))
        out[t, yd, xd] = events[t, ys, xs]
    return out


def centroid(spikes: np.ndarray) -> np.ndarray | None:
    """Mean (row, col) of the spiking pixels of bool[T, H, W] summed over T; None without spikes."""
    rc = np.argwhere(spikes.sum(0) > 0)
    return rc.mean(0) if len(rc) else None


def follow_error(selective: np.ndarray, start: int, velocity: tuple[float, float], window: int = 40):
    """How far the peak ended from where its socket drifted to: (before, end, expected, error px).

    `selective` bool[T, H, W]; `before` is the peak's centroid over the `window // 2` steps before
    `start`, `end` over the last `window` steps, `expected` = before + velocity * elapsed. Any of
    them is None when the peak was absent.
    """
    T = selective.shape[0]
    before, end = centroid(selective[start - window // 2:start]), centroid(selective[-window:])
    expected = None if before is None else before + np.asarray(velocity) * (T - window // 2 - start)
    err = None if end is None or expected is None else float(np.hypot(*(end - expected)))
    return before, end, expected, err
