"""The paper's Figure 6 analogue: when each component spikes, every event marked, with field snapshots.

The layout is fixed in inches (no automatic layout), so event labels can be packed into levels
from their measured widths: they never overlap each other or the title, at any run length.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.transforms import blended_transform_factory

# Pipeline order (camera -> DNFs -> gate -> classifier -> state machine -> actor); populations not
# listed here follow in the order they come.
ROWS = ("input", "selective", "inhibitor", "memory", "gate_row", "gate", "select", "gated", "cls_in", "cls_c1",
        "cls_p1", "cls_c2", "cls_p2", "cls_fc1", "cls_out", "readout", "match", "nonmatch", "eb1_intention",
        "eb1_cos", "eb1_cod", "precondition", "eb2_intention", "eb2_cos", "pacemaker", "window", "descend",
        "actor")
FIELDS = ("input", "selective", "memory", "gated")
LABEL_SIZE, TITLE_SIZE = 7, 10
DPI = 110

# inches: figure width, left margin (row names), right margin (colour bars), raster row height
_W, _LEFT, _RIGHT, _ROW = 14.0, 1.2, 1.0, 0.2
_TITLE, _LEVEL, _XLABEL, _CAPTION, _SNAP_TITLE, _BOTTOM = 0.5, 0.2, 0.55, 0.35, 0.35, 0.15


def rows_of(spikes: Mapping[str, np.ndarray]) -> list[str]:
    """Every population of `spikes`, in pipeline order (ROWS first, any other after)."""
    return [r for r in ROWS if r in spikes] + [r for r in spikes if r not in ROWS]


def event_colour(label: str) -> str:
    """The colour of an event's line and label, by kind (peaks, classes, CoD, CoS, EB2)."""
    for prefix, colour in (("CoD", "tab:red"), ("CoS", "tab:green"), ("EB2", "tab:purple"),
                           ("peak", "tab:blue"), ("classified", "0.35"), ("precondition", "tab:olive")):
        if label.startswith(prefix):
            return colour
    return "0.2"


def pack_levels(spans: Sequence[tuple[float, float]], gap: float) -> list[int]:
    """Level of each (left, right) span so that spans of one level are `gap` apart (greedy, in order)."""
    ends: list[float] = []
    levels = []
    for left, right in spans:
        level = next((k for k, end in enumerate(ends) if left >= end + gap), len(ends))
        if level == len(ends):
            ends.append(right)
        else:
            ends[level] = right
        levels.append(level)
    return levels


def _label_spans(fig: Figure, marks: Sequence[tuple[str, int]], x_px, right_px: float) -> list[tuple[float, float, str]]:
    """Each label's pixel span and alignment: from its line rightwards, or leftwards where it would
    leave the figure."""
    renderer = fig.canvas.get_renderer()
    spans = []
    for label, step in marks:
        probe = fig.text(0, 0, label, fontsize=LABEL_SIZE)
        width = probe.get_window_extent(renderer).width
        probe.remove()
        x = x_px(step)
        spans.append((x, x + width, "left") if x + width <= right_px else (x - width, x, "right"))
    return spans


def raster_figure(spikes: Mapping[str, np.ndarray], images: Mapping[str, np.ndarray],
                  moments: Sequence[tuple[str, int]], title: str = "",
                  snapshots: Sequence[tuple[str, int]] | None = None,
                  sockets: Mapping[str, Sequence[float]] | None = None,
                  image_units: Mapping[str, str] | None = None) -> Figure:
    """The raster figure (see `raster`); event labels carry gid "event-label", the title "title"."""
    rows = rows_of(spikes)
    T = spikes[rows[0]].shape[0]
    marks = sorted(((label, t) for label, t in moments if t is not None and 1 <= t <= T), key=lambda m: m[1])
    if snapshots is None:
        snapshots = marks if len(marks) <= 7 else marks[:5] + marks[-2:]
    snaps = [(label, t) for label, t in snapshots if t is not None and 1 <= t <= T]
    fields = [f for f in FIELDS if f in images] if snaps else []
    fig = Figure(figsize=(_W, 10.0), dpi=DPI)
    FigureCanvasAgg(fig)

    width = _W - _LEFT - _RIGHT
    x_px = lambda step: (_LEFT + step / (T + 1) * width) * DPI  # noqa: E731 - data x -> figure pixels
    spans = _label_spans(fig, marks, x_px, (_W - 0.1) * DPI)
    levels = pack_levels([(a, b) for a, b, _ in spans], gap=0.06 * DPI)
    n_levels = max(levels, default=-1) + 1
    snap_side = min(1.6, width / max(len(snaps), 1) - 0.15)
    heights = [_BOTTOM] + [snap_side + _SNAP_TITLE] * len(fields) + \
        ([_CAPTION] if fields else []) + [_XLABEL, _ROW * len(rows), _LEVEL * n_levels + 0.1, _TITLE]
    H = float(sum(heights))
    fig.set_size_inches(_W, H)
    top = H - _TITLE
    ax_top = top - (_LEVEL * n_levels + 0.1)
    ax_h = _ROW * len(rows)
    ax = fig.add_axes((_LEFT / _W, (ax_top - ax_h) / H, width / _W, ax_h / H))
    _draw_rows(ax, spikes, rows, T)
    fig.text(0.5, (H - _TITLE / 2) / H, title or "pipeline activity (a row spikes when any of its neurons does)",
             ha="center", va="center", fontsize=TITLE_SIZE, gid="title")
    _draw_events(fig, ax, marks, spans, levels, ax_top, H)
    y = ax_top - ax_h - _XLABEL
    if fields:
        fig.text(_LEFT / _W, (y - _CAPTION / 2) / H, _caption(fields, sockets), fontsize=8, va="center")
        y -= _CAPTION
    for field in fields:
        y -= _SNAP_TITLE + snap_side
        _draw_snapshots(fig, images[field], field, snaps, sockets, (image_units or {}).get(field, ""),
                        y, snap_side, width, H)
    return fig


def _draw_rows(ax, spikes: Mapping[str, np.ndarray], rows: Sequence[str], T: int) -> None:
    """One row per population: a tick where any neuron spikes, taller the more of them do."""
    t = np.arange(1, T + 1)
    for i, name in enumerate(rows):
        s = np.asarray(spikes[name]).reshape(T, -1)
        active = s.any(axis=1)
        frac = s.sum(axis=1) / s.shape[1]
        ax.scatter(t[active], np.full(active.sum(), i), s=6 + 30 * np.sqrt(frac[active]), marker="|",
                   color=f"C{i % 10}")
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.set_ylim(len(rows) - 0.5, -0.5)
    ax.set_xlim(0, T + 1)
    ax.set_xlabel("time step (20 ms of events each)")


def _draw_events(fig: Figure, ax, marks, spans, levels, ax_top: float, H: float) -> None:
    """A dashed line per event through the raster, its label on its level above it (lines of higher
    levels pass behind the labels below them)."""
    lab = fig.add_axes((_LEFT / _W, ax_top / H, (_W - _LEFT - _RIGHT) / _W,
                        (_LEVEL * (max(levels, default=0) + 1) + 0.1) / H), sharex=ax)
    lab.set_axis_off()
    lab.set_ylim(0, 1)
    to_px = blended_transform_factory(lab.transData, lab.transAxes)
    n = max(levels, default=0) + 1
    for (label, step), (_, _, align), level in zip(marks, spans, levels):
        colour = event_colour(label)
        ax.axvline(step, color=colour, lw=0.6, ls="--", alpha=0.7)
        y = (level + 0.5) / n
        lab.plot([step, step], [0, y], color=colour, lw=0.6, alpha=0.7, transform=to_px, zorder=1)
        lab.text(step, y, label, fontsize=LABEL_SIZE, color=colour, ha=align, va="center", transform=to_px,
                 gid="event-label", clip_on=False, zorder=3,
                 bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0})  # hides lines passing behind


def _caption(fields: Sequence[str], sockets) -> str:
    """The line under the raster saying what the snapshots show."""
    boxes = "; cyan boxes: the sockets at the home pose" if sockets else ""
    window = "; gated: the window the gate cuts around the peak" if "gated" in fields else ""
    return (f"Below: {', '.join(fields)} at the events named above each column, one colour scale per row "
            f"(its bar on the right){boxes}{window}.")


def _draw_snapshots(fig: Figure, frames: np.ndarray, field: str, snaps, sockets, unit: str, y: float,
                    side: float, width: float, H: float) -> None:
    """One row of a field's snapshots on one colour scale, its colour bar and the socket outlines."""
    picked = [np.asarray(frames[t - 1]) for _, t in snaps]
    vmin = min(0.0, min(float(v.min()) for v in picked))
    vmax = max(1.0, max(float(v.max()) for v in picked))
    col = width / len(snaps)
    image = None
    for c, ((label, step), v) in enumerate(zip(snaps, picked)):
        a = fig.add_axes(((_LEFT + c * col + (col - side) / 2) / _W, y / H, side / _W, side / H))
        image = a.imshow(v, cmap="magma", interpolation="nearest", vmin=vmin, vmax=vmax)
        a.set_xticks([])
        a.set_yticks([])
        a.set_title(f"{label}\n(t={step})", fontsize=LABEL_SIZE, color=event_colour(label))
        if c == 0:
            a.set_ylabel(field, fontsize=8)
        if sockets and v.shape == (80, 80):
            for name, (x0, y0, x1, y1) in sockets.items():
                a.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, ec="cyan", lw=0.6))
                if c == 0:
                    a.text(x0 - 0.5, y0 - 1.5, name, color="cyan", fontsize=5, va="bottom")
    cax = fig.add_axes(((_W - _RIGHT + 0.25) / _W, y / H, 0.12 / _W, side / H), label=f"colour bar of {field}")
    bar = fig.colorbar(image, cax=cax)
    bar.set_label(unit, fontsize=6)
    bar.ax.tick_params(labelsize=6)


def raster(spikes: dict[str, np.ndarray], images: dict[str, np.ndarray], moments: list[tuple[str, int]],
           path: str | Path, title: str = "", snapshots: Sequence[tuple[str, int]] | None = None,
           sockets: Mapping[str, Sequence[float]] | None = None,
           image_units: Mapping[str, str] | None = None) -> Path:
    """Spikes per step of every population (a row each), every event marked, and field snapshots.

    spikes: name -> bool[T, ...]; images: field name -> [T, H, W] (v of the DNFs, recent spike
    counts of the input and gated fields); moments: (label, step) pairs, 1-based, all drawn as
    labelled lines; snapshots: the subset shown as field snapshots (default: up to 7 of moments);
    sockets: name -> (x0, y0, x1, y1) in field pixels, outlined on 80x80 snapshots; image_units:
    field -> what its colour bar measures.
    """
    fig = raster_figure(spikes, images, moments, title, snapshots, sockets, image_units)
    fig.savefig(path)
    return Path(path)
