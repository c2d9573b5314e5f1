"""PNG plots of sweep records (trial sweeps) and tables (parameter scans).

Figures are built with `matplotlib.figure.Figure` and saved through the Agg canvas, so nothing here
touches pyplot's global state or opens a window. Every function takes decoded records or table
rows (lists of dicts, as `sweep.read_records` returns), writes one PNG to `path` and returns the
path. Missing values (None, NaN) are left out and the number of points kept is shown.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from neurojax.experiments import stats

_OK, _FAIL = "tab:green", "tab:red"


def _figure(ncols: int = 1, width: float = 5.0, height: float = 4.0) -> tuple[Figure, list]:
    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(1, ncols, i + 1) for i in range(ncols)]


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def _number(v: Any) -> float:
    """A record value as float, NaN for None or anything non-numeric."""
    if isinstance(v, (bool, int, float, np.number)):
        return float(v)
    return math.nan


def _xy(record: Mapping, xy: str | tuple[str, str]) -> tuple[float, float]:
    """A record's point: two scalar fields, or one field holding an [x, y] list."""
    if isinstance(xy, str):
        v = record.get(xy)
        pair = isinstance(v, (list, tuple)) and len(v) == 2
        return (_number(v[0]), _number(v[1])) if pair else (math.nan, math.nan)
    return _number(record.get(xy[0])), _number(record.get(xy[1]))


def contact_scatter(records: Sequence[Mapping], board_outlines: Sequence[Any], path: str | Path,
                    xy: str | tuple[str, str] = ("contact_x_mm", "contact_y_mm"), success: str = "success",
                    labels: Sequence[str] | None = None, zones: Sequence[Any] = (), zone_label: str = "success zone",
                    outline_label: str | None = None, circles: Sequence[Any] = (),
                    circle_label: str = "success radius", target: str = "target") -> Path:
    """Contact points (mm, board/world frame) over the socket outlines, green = success, red = failure.

    Args: board_outlines: polygons, each an array [k, 2] of corners in mm in the frame of the
      contact points, e.g. `socketboard.socket_outlines(rig.scene) * 1e3` (metres -> mm, world frame).
      xy: the contact fields: (x field, y field) or one field holding [x, y].
      labels: optional name per outline, drawn at its centre (e.g. `socketboard.SOCKETS`).
      zones: optional polygons drawn dashed: where a contact point counts as a success (the plug's
      footprint overlapping the perimeter reaches beyond the outline), labelled `zone_label`.
      outline_label: optional legend entry of the outlines (e.g. when they are a success rule too).
      circles: optional (x, y, radius) rows in mm drawn dotted, labelled `circle_label`.
      target: the field naming the socket a trial aimed for; with `labels`, a dotted line joins each
      failed contact to the centre of that socket's outline.
    Trials without a contact point (None/NaN) are counted in the title, not drawn.
    """
    fig, (ax,) = _figure(width=6.0, height=5.0)
    for i, poly in enumerate(board_outlines):
        corners = np.asarray(poly, np.float64).reshape(-1, 2)
        ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor="0.3", linewidth=1.2,
                             label=outline_label if i == 0 else None))
        if labels is not None:
            cx, cy = corners.mean(0)
            ax.annotate(labels[i], (cx, cy), ha="center", va="center", color="0.4", fontsize=8)
    for i, poly in enumerate(zones):
        ax.add_patch(Polygon(np.asarray(poly, np.float64).reshape(-1, 2), closed=True, fill=False,
                             edgecolor=_OK, linestyle="--", linewidth=0.8, label=zone_label if i == 0 else None))
    for i, (cx, cy, r) in enumerate(np.asarray(circles, np.float64).reshape(-1, 3)):
        ax.add_patch(Circle((cx, cy), r, fill=False, edgecolor="tab:blue", linestyle=":", linewidth=0.9,
                            label=circle_label if i == 0 else None))
    pts = np.array([_xy(r, xy) for r in records], np.float64).reshape(-1, 2)
    ok = np.array([bool(r.get(success)) for r in records], bool)
    has = ~np.isnan(pts).any(1)
    for sel, colour, name in ((has & ok, _OK, "success"), (has & ~ok, _FAIL, "failure")):
        ax.scatter(pts[sel, 0], pts[sel, 1], s=14, c=colour, alpha=0.7, label=f"{name} ({sel.sum()})")
    _aimed_lines(ax, records, pts, has & ~ok, board_outlines, labels, target)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"contact points: {has.sum()} of {len(records)} trials made contact")
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def _aimed_lines(ax, records, pts, failed, outlines, labels, target: str) -> None:
    """A dotted line from each failed contact to the centre of the socket its trial aimed for."""
    if labels is None:
        return
    centres = {name: np.asarray(p, np.float64).reshape(-1, 2).mean(0) for name, p in zip(labels, outlines)}
    aimed = [(pts[i], centres[r.get(target)]) for i, r in enumerate(records) if failed[i] and r.get(target) in centres]
    for j, (p, c) in enumerate(aimed):
        ax.plot([p[0], c[0]], [p[1], c[1]], color=_FAIL, lw=0.7, ls=":", alpha=0.6,
                label="failure to the socket aimed for" if j == 0 else None)


def success_by_target(records: Sequence[Mapping], path: str | Path, target: str = "target",
                      success: str = "success") -> Path:
    """Success rate per target socket with Wilson 95 % intervals; n is written above each bar."""
    table = stats.summarize(records, {"rate": ("rate", success)}, by=target)
    names = [str(g) for g in table]
    est = [table[g]["rate"] for g in table]
    val = np.array([e["value"] for e in est], np.float64)
    lo = np.array([e["ci95"][0] for e in est], np.float64)
    hi = np.array([e["ci95"][1] for e in est], np.float64)
    fig, (ax,) = _figure(width=max(4.0, 1.2 * len(names) + 2))
    x = np.arange(len(names))
    ax.bar(x, np.nan_to_num(val), color="tab:blue", alpha=0.8)
    ax.errorbar(x, val, yerr=np.clip(np.nan_to_num([val - lo, hi - val]), 0, None), fmt="none", ecolor="k", capsize=4)
    for xi, e in zip(x, est):
        ax.annotate(f"n={e['n']}", (xi, 1.02), ha="center", fontsize=8)
    ax.set_xticks(x, names)
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("success rate (Wilson 95 % CI)")
    ax.set_xlabel(target)
    return _save(fig, path)


def histograms(records: Sequence[Mapping], fields: Sequence[str], path: str | Path, bins: int = 30,
               by: str | None = None) -> Path:
    """One histogram per field (e.g. offset_mm, time_to_contact_s), side by side.

    `by` (e.g. "success") overlays one histogram per value of that field. Non-finite values are
    dropped; each panel's title gives the count kept and the mean.
    """
    fig, axes = _figure(ncols=max(1, len(fields)), width=4.0, height=3.5)
    groups = [None] if by is None else sorted({r.get(by) for r in records}, key=stats.group_order)
    for ax, field in zip(axes, fields):
        all_x = np.array([_number(r.get(field)) for r in records], np.float64)
        all_x = all_x[np.isfinite(all_x)]
        edges = np.histogram_bin_edges(all_x, bins) if all_x.size else bins
        for g in groups:
            x = np.array([_number(r.get(field)) for r in records if by is None or r.get(by) == g])
            x = x[np.isfinite(x)]
            if x.size:
                ax.hist(x, edges, alpha=0.6 if by else 0.9, label=None if by is None else f"{by}={g}")
        mean = f", mean {all_x.mean():.3g}" if all_x.size else ""
        ax.set_title(f"{field} (n={all_x.size}{mean})", fontsize=9)
        ax.set_xlabel(field)
        ax.set_ylabel("count")
        if by is not None and all_x.size:
            ax.legend(fontsize=7)
    return _save(fig, path)


def _levels(table: Sequence[Mapping], field: str) -> list:
    return sorted({r.get(field) for r in table if r.get(field) is not None}, key=stats.group_order)


def scan_title(table: Sequence[Mapping], value: str, over: str, config: str | None, unit: str = "points") -> str:
    """A scan plot's title: what it shows, over what, from how many rows with a value (n) and,
    when given, which config."""
    n = sum(bool(np.isfinite(_number(r.get(value)))) for r in table)
    return f"{value} over {over} (n = {n} {unit}" + (f"; config {config})" if config else ")")


def heatmap(table: Sequence[Mapping], x: str, y: str, value: str, path: str | Path,
            config: str | None = None) -> Path:
    """`value` over a 2-D scan grid: one cell per (x, y) level pair, the mean of its rows.

    Rows repeating a grid point (several seeds) are averaged; empty cells stay blank. Cell values
    are written in when the grid is at most 12 x 12. The title gives n and the `config` name.
    """
    xs, ys = _levels(table, x), _levels(table, y)
    grid = np.full((len(ys), len(xs)), np.nan)
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            grid[j, i] = stats.mean_ci(_number(r.get(value)) for r in table
                                       if r.get(x) == xv and r.get(y) == yv).value
    fig, (ax,) = _figure(width=6.0, height=5.0)
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label=value)
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(scan_title(table, value, f"{x} x {y}", config), fontsize=9)
    if len(xs) <= 12 and len(ys) <= 12:
        for (j, i), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.annotate(f"{v:.3g}", (i, j), ha="center", va="center", fontsize=7, color="w")
    return _save(fig, path)


def lines(table: Sequence[Mapping], x: str, value: str, group: str | None, path: str | Path,
          config: str | None = None) -> Path:
    """`value` against `x`, one line per `group` level (or one line when `group` is None).

    Rows repeating a point are averaged and, where a point has >= stats.MIN_N rows, shaded with the
    95 % interval of their mean (as summaries give it). `x` must be numeric. The title gives n and
    the `config` name.
    """
    fig, (ax,) = _figure(width=6.0, height=4.0)
    groups = [None] if group is None else _levels(table, group)
    for g in groups:
        rows = [r for r in table if group is None or r.get(group) == g]
        xs = _levels(rows, x)
        est = [stats.mean_ci((_number(r.get(value)) for r in rows if r.get(x) == xv), method="auto") for xv in xs]
        xf = np.array([_number(v) for v in xs], np.float64)
        mid = np.array([e.value for e in est], np.float64)
        ax.plot(xf, mid, marker="o", ms=3, label=None if group is None else f"{group}={g}")
        lo = np.array([e.lo for e in est], np.float64)
        hi = np.array([e.hi for e in est], np.float64)
        if np.isfinite(lo).any():
            ax.fill_between(xf, lo, hi, alpha=0.2)
    ax.set_xlabel(x)
    ax.set_ylabel(value)
    ax.set_title(scan_title(table, value, x, config), fontsize=9)
    if group is not None and groups:
        ax.legend(fontsize=8)
    return _save(fig, path)
