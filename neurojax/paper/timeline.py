"""Read the pipeline's event timeline off recorded spikes (host side, numpy)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from neurojax.paper.actor import DIRECTIONS

NSM_NODES = ("eb1_intention", "eb1_cos", "eb1_cod", "precondition", "eb2_intention", "eb2_cos")


def first(steps: np.ndarray) -> int | None:
    idx = np.flatnonzero(steps)
    return int(idx[0]) + 1 if idx.size else None


def socket_counts(selective: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    """int[T, n]: spiking selective-DNF neurons per step in each socket's region."""
    T = selective.shape[0]
    onehot = np.eye(n, dtype=np.float32)[labels.reshape(-1)]  # f32 matmul runs in BLAS; counts < 2**24 stay exact
    return (selective.reshape(T, -1).astype(np.float32) @ onehot).astype(np.int32)


def peak_sockets(counts: np.ndarray, peak_min: int) -> np.ndarray:
    """int[T]: the socket holding most selective spikes at each step, -1 where fewer than `peak_min` spike."""
    return np.where(counts.sum(axis=1) >= peak_min, np.argmax(counts, axis=1), -1)


def settled_peaks(where: np.ndarray, classes: Sequence[str], settle: int = 3) -> tuple[list[str], list[int]]:
    """(sockets, 1-based steps) where a peak settled: `settle` consecutive steps on one socket, a new one."""
    visited, steps, run_q, run_n = [], [], -1, 0
    for t in range(where.shape[0]):
        run_n = run_n + 1 if where[t] == run_q else 1
        run_q = where[t]
        if run_q >= 0 and run_n == settle and (not visited or visited[-1] != classes[run_q]):
            visited.append(classes[run_q])
            steps.append(t - settle + 2)
    return visited, steps


def final_selection(where: np.ndarray, visited: Sequence[str], classes: Sequence[str]) -> str | None:
    """The socket under the peak at the last step, else the last one a peak settled on."""
    return classes[where[-1]] if where[-1] >= 0 else (visited[-1] if visited else None)


def eb2_onset(eb2_intention: np.ndarray, cos_step: int | None) -> int | None:
    """First step of the EB2 intention at or after the EB1 CoS (1-based)."""
    T = eb2_intention.shape[0]
    return first(eb2_intention & (np.arange(T) + 1 >= (cos_step or T + 1)))


def seen_sockets(where: np.ndarray, visited: Sequence[str], visit_steps: Sequence[int],
                 classes: Sequence[str]) -> np.ndarray:
    """int[T]: the socket under the peak per step; where there is none, that of the last settled peak."""
    last = np.full(where.shape[0], -1)
    for step, name in zip(visit_steps, visited):
        last[step - 1:] = list(classes).index(name)
    return np.where(where >= 0, where, last)


def score_classifications(classifications: Sequence[dict], seen: np.ndarray, classes: Sequence[str],
                          onset: int | None) -> tuple[list[str], int]:
    """(classes answered during the search, how many were right): each read-out classification before the
    EB2 onset against the socket seen at that step (`seen_sockets`: the gate closes a few steps before
    the classifier answers, so the last settled peak counts where the peak has gone)."""
    end = onset or seen.shape[0] + 1
    answers = [e for e in classifications if e["step"] < end]
    right = sum(int(seen[e["step"] - 1] >= 0 and classes[seen[e["step"] - 1]] == e["class"]) for e in answers)
    return [e["class"] for e in answers], right


def timeline(spikes: dict[str, np.ndarray], classes: tuple[str, ...], labels: np.ndarray | None,
             classifier_out: str, peak_min: int = 10, settle: int = 3,
             counts: np.ndarray | None = None) -> dict:
    """Event steps (Lava steps, 1-based) of a run from its spike probes (name -> bool[T, ...]).

    labels: int[H, W] socket index of each selective-DNF pixel; or give `counts` int[T, n_sockets]
    (`socket_counts`) instead of spikes["selective"]. A peak "settles" on a socket when at least
    `peak_min` selective neurons spike for `settle` consecutive steps with most of them in that
    socket's region; `visited` lists the sockets in the order peaks settled.
    """
    if counts is None:
        counts = socket_counts(spikes["selective"], labels, len(classes))
    T = counts.shape[0]
    count = counts.sum(axis=1)
    where = peak_sockets(counts, peak_min)
    visited, settled = settled_peaks(where, classes, settle)
    cls = spikes[classifier_out].reshape(T, -1)
    classifications = [{"step": int(t) + 1, "class": classes[int(np.argmax(cls[t]))]}
                       for t in np.flatnonzero(cls.any(axis=1))]
    node = {k: spikes[k].reshape(T) for k in NSM_NODES}
    cos = first(node["eb1_cos"])
    release = None
    if cos is not None:
        quiet = np.flatnonzero(~node["precondition"][cos - 1:])
        release = int(quiet[0]) + cos if quiet.size else None
    onset = eb2_onset(node["eb2_intention"], cos)
    actor = spikes["actor"].reshape(T, -1)
    window = actor[onset - 1:onset + 9] if onset else actor[:0]
    return {
        "first_spike": {**{k: first(v.reshape(T, -1).any(axis=1)) for k, v in spikes.items()},
                        "selective": first(count > 0)},
        "first_dnf_spike_step": first(count > 0),
        "peak_formed_step": settled[0] if settled else None,
        "peak_location": visited[0] if visited else None,
        "visited": visited,
        "visit_steps": settled,
        "final_selection": final_selection(where, visited, classes),
        "classifications": classifications,
        "first_classification": classifications[0] if classifications else None,
        "cod_steps": [int(t) + 1 for t in np.flatnonzero(node["eb1_cod"])],
        "cos_step": cos,
        "precondition_release_step": release,
        "eb2_onset_step": onset,
        "actor_output": [int(v) for v in window.any(axis=0)] if onset else [0] * len(DIRECTIONS),
    }


class Event(NamedTuple):
    """One moment of a run's timeline: its step, a short label (figures) and the rest of its line (console)."""
    step: int
    label: str
    detail: str = ""


def _classification_runs(classifications: list[dict]) -> list[tuple[int, int, str, int]]:
    """Successive classifications of one class merged: (first step, last step, class, count)."""
    runs: list[list] = []
    for c in classifications:
        if runs and runs[-1][2] == c["class"]:
            runs[-1][1], runs[-1][3] = c["step"], runs[-1][3] + 1
        else:
            runs.append([c["step"], c["step"], c["class"], 1])
    return [tuple(r) for r in runs]


def events(tl: dict) -> list[Event]:
    """Every event of timeline `tl` in time order: first DNF spike, each peak, each change of class,
    each CoD, CoS, the precondition's release and EB2's onset."""
    out = []
    if tl["first_dnf_spike_step"] is not None:
        out.append(Event(tl["first_dnf_spike_step"], "first DNF spike"))
    for i, (socket, step) in enumerate(zip(tl["visited"], tl["visit_steps"])):
        out.append(Event(step, f"peak on {socket}", "(the selective peak forms)" if i == 0 else "(the peak moves)"))
    for first_step, last, cls, n in _classification_runs(tl["classifications"]):
        more = f"({n} times, last at step {last})" if n > 1 else ""
        out.append(Event(first_step, f"classified {cls}", more))
    for i, step in enumerate(tl["cod_steps"]):
        out.append(Event(step, f"CoD {i + 1}", "(mismatch: the memory inhibits this socket)"))
    for key, label, detail in (("cos_step", "CoS", "(match: the target is found)"),
                               ("precondition_release_step", "precondition off", ""),
                               ("eb2_onset_step", "EB2 on", "(servoing starts)")):
        if tl[key] is not None:
            out.append(Event(tl[key], label, detail))
    return sorted(out, key=lambda e: e.step)


def first_spike_table(first_spike: dict[str, int | None], columns: int = 4) -> str:
    """Populations and the step of their first spike, earliest first, "never" for silent ones."""
    order = sorted(first_spike.items(), key=lambda kv: (kv[1] is None, kv[1] or 0, kv[0]))
    width = max((len(k) for k in first_spike), default=0)
    cells = [f"{name:<{width}} {'never' if step is None else step:>5}" for name, step in order]
    return "\n".join("  " + "   ".join(cells[i:i + columns]) for i in range(0, len(cells), columns))
