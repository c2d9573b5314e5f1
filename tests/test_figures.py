"""Figures a reader can use without the code (issue 17, 6): raster labels that never overlap, field
snapshots with colour bars, units and sockets, every event marked, scan plots with n and config.

The runs are synthetic (random spikes, a dense timeline), so each figure renders in about a second."""
import itertools
from pathlib import Path

import numpy as np
import pytest

from neurojax.experiments import figures, record_plots
from neurojax.experiments import home_pose as home
from neurojax.paper.timeline import events

SOCKETS = {"usb": (50.0, 45.0, 62.0, 53.0), "ethernet": (14.0, 40.0, 28.0, 60.0),
           "hdmi": (14.0, 12.0, 30.0, 22.0), "displayport": (50.0, 12.0, 66.0, 22.0)}
UNITS = {"input": "spikes in the last 5 steps", "selective": "voltage v (Loihi integer units)",
         "memory": "voltage v (Loihi integer units)", "gated": "spikes in the last 5 steps"}


def _timeline(T: int) -> dict:
    """A run of T steps as busy as `--target ethernet --steps 400`: three CoDs, four peaks, classes
    changing, CoS, precondition and EB2 within a few steps, and events scaled to the run length."""
    at = lambda f: max(1, min(T, round(f * T)))  # noqa: E731
    cls = [{"step": at(f), "class": c} for f, c in ((0.15, "usb"), (0.31, "hdmi"), (0.385, "hdmi"), (0.44, "displayport"),
                                                     (0.515, "displayport"), (0.59, "ethernet"), (0.6, "ethernet"),
                                                     (0.91, "displayport"), (0.96, "ethernet"))]
    return {"first_dnf_spike_step": at(0.015), "visited": ["usb", "hdmi", "displayport", "ethernet"],
            "visit_steps": [at(0.06), at(0.215), at(0.38), at(0.53)], "classifications": cls,
            "first_classification": cls[0], "cod_steps": [at(0.152), at(0.318), at(0.448)],
            "cos_step": at(0.597), "precondition_release_step": at(0.6) + 1, "eb2_onset_step": at(0.617),
            "final_selection": "ethernet", "actor_output": [0, 1, 0, 0, 1], "first_spike": {}}


def _run(T: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    shapes = {r: (80, 80) if r in ("input", "selective", "memory", "gate", "gate_row", "select", "window")
              else (40, 40) if r == "gated" else (4,) for r in figures.ROWS}
    spikes = {r: rng.random((T, *shape)) < 0.05 for r, shape in shapes.items()}
    images = {f: rng.integers(-50, 200, (T, *shapes[f])) for f in figures.FIELDS}
    return spikes, images


def _render(T: int):
    spikes, images = _run(T)
    tl = _timeline(T)
    fig = figures.raster_figure(spikes, images, home.moments(tl), title=f"neurojax pipeline, {T} steps, target ethernet",
                                snapshots=home.snapshots(tl), sockets=SOCKETS, image_units=UNITS)
    fig.canvas.draw()
    return fig, tl


def _boxes(fig, gid: str):
    renderer = fig.canvas.get_renderer()
    return [(t.get_text(), t.get_window_extent(renderer)) for t in fig.findobj(lambda a: a.get_gid() == gid)]


@pytest.mark.parametrize("T", [60, 400, 2000])
def test_event_labels_never_overlap_each_other_or_the_title(T):
    fig, tl = _render(T)
    labels = _boxes(fig, "event-label")
    (_, title), = _boxes(fig, "title")
    assert len(labels) == len(events(tl))  # every event is marked
    for (a, box_a), (b, box_b) in itertools.combinations(labels, 2):
        assert not box_a.overlaps(box_b), (T, a, b)
    width, height = fig.canvas.get_width_height()
    for name, box in labels:
        assert not box.overlaps(title), (T, name)
        assert 0 <= box.x0 and box.x1 <= width and box.y1 <= height, (T, name)


def test_every_nsm_event_is_marked():
    tl = _timeline(400)
    marked = [label for label, _ in home.moments(tl)]
    for label in ("CoD 1", "CoD 2", "CoD 3", "peak on usb", "peak on hdmi", "peak on displayport", "peak on ethernet",
                  "classified hdmi", "CoS", "precondition off", "EB2 on"):
        assert label in marked
    assert marked.count("classified displayport") == 2  # each change of class, not each spike


def test_snapshots_have_colour_bars_with_units_a_caption_and_sockets():
    fig, _ = _render(400)
    bars = {ax.get_label(): ax.get_ylabel() for ax in fig.axes if ax.get_label().startswith("colour bar")}
    assert bars == {f"colour bar of {f}": UNITS[f] for f in figures.FIELDS}
    texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text") and hasattr(a, "get_gid"))]
    caption = [t for t in texts if t.startswith("Below:")]
    assert caption and "cyan boxes: the sockets" in caption[0]
    for name in SOCKETS:
        assert texts.count(name) == 3  # named on the first snapshot of each 80x80 field
    boxes = [p for ax in fig.axes for p in ax.patches if p.get_edgecolor()[:3] == (0.0, 1.0, 1.0)]
    assert len(boxes) == 3 * 7 * len(SOCKETS)  # outlined on every 80x80 snapshot


def test_every_population_has_a_row():
    spikes, images = _run(50)
    spikes["some_new_population"] = np.zeros((50, 3), bool)
    fig = figures.raster_figure(spikes, images, [], title="rows")
    rows = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert rows == figures.rows_of(spikes) and set(rows) == set(spikes)


def test_scan_plots_have_a_title_with_n_and_the_config(tmp_path, monkeypatch):
    saved = []
    monkeypatch.setattr(record_plots, "_save", lambda fig, path: saved.append(fig) or Path(path))
    table = [{"vth": v, "du": d, "seed": s, "rate": 0.1 * v + 0.001 * d + 0.01 * s}
             for v in (1, 2, 4) for d in (100, 300) for s in range(2)]
    record_plots.heatmap(table, "vth", "du", "rate", tmp_path / "m.png", config="configs/paper.toml")
    record_plots.lines(table, "vth", "rate", "du", tmp_path / "l.png", config="configs/paper.toml")
    titles = [fig.axes[0].get_title() for fig in saved]
    assert titles == ["rate over vth x du (n = 12 points; config configs/paper.toml)",
                      "rate over vth (n = 12 points; config configs/paper.toml)"]


def test_contacts_show_which_socket_a_failed_trial_aimed_for(tmp_path, monkeypatch):
    saved = []
    monkeypatch.setattr(record_plots, "_save", lambda fig, path: saved.append(fig) or Path(path))
    outlines = np.array([[[0, 0], [10, 0], [10, 6], [0, 6]], [[-20, 0], [-12, 0], [-12, 6], [-20, 6]]], float)
    recs = [{"target": "b", "success": False, "contact_x_mm": 4.0, "contact_y_mm": 2.0},
            {"target": "a", "success": True, "contact_x_mm": 5.0, "contact_y_mm": 3.0}]
    record_plots.contact_scatter(recs, outlines, tmp_path / "c.png", labels=["a", "b"])
    (line,) = saved[0].axes[0].get_lines()
    assert line.get_label() == "failure to the socket aimed for"
    assert np.allclose(np.column_stack(line.get_data()), [[4.0, 2.0], [-16.0, 3.0]])
