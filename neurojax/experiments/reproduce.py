"""Many home-pose runs at once (seeds x targets), reduced on the device to what the timeline needs.

One compiled program renders each seed's events, runs the pipeline once per target on them and
returns per step the selective DNF's spike count per socket region plus the spikes of the small
populations, so hundreds of runs fit in memory. Used for the reproduction table in
docs/reproduction.md (`neurojax reproduce`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.paper import reference
from neurojax.paper.wiring import build_pipeline
from neurojax.experiments.home_pose import load_rig, make_home_events, socket_labels
from neurojax.paper.timeline import timeline

SMALL = ("inhibitor", "readout", "match", "nonmatch", "eb1_intention", "eb1_cos", "eb1_cod",
         "precondition", "eb2_intention", "eb2_cos", "actor")
EVENTS = ("first_dnf_spike_step", "peak_formed_step", "first_classification_step", "first_cod_step",
          "second_peak_step", "cos_step", "eb2_onset_step")
PAPER = reference.timeline()  # the paper's on-chip timeline (configs/paper_results.toml)


def make_runner(cfg, numerics: str, steps: int):
    """jitted (keys[S], users[G, 4]) -> (counts[S, G, T, 4], small spikes dict [S, G, T, n])."""
    rig = load_rig(cfg.run.scene)
    pops = build_pipeline(cfg, numerics).net.spec.populations
    pipe = build_pipeline(cfg, numerics, probes=("selective.s",) + tuple(f"{k}.s" for k in SMALL if k in pops))
    net = pipe.net
    labels = socket_labels(rig, cfg.input.shape)
    onehot = jnp.asarray(np.eye(len(pipe.classes), dtype=np.int32)[labels.reshape(-1)])
    events_of = make_home_events(rig)

    def one(events, user):
        def body(s, ev):
            s, out = net.step(net.params, s, {"events": ev, "user": user, "contact": jnp.zeros((1,), bool)})
            counts = out.pop("selective.s").reshape(-1).astype(jnp.int32) @ onehot
            return s, (counts, out)
        return jax.lax.scan(body, net.state, events)[1]

    def per_seed(key, users):
        return jax.vmap(lambda u: one(events_of(key, steps), u))(users)

    return pipe, labels, jax.jit(jax.vmap(per_seed, in_axes=(0, None)))


def run(cfg, seeds, targets, steps: int, numerics: str = "fixed", batch: int = 16,
        on_batch: Callable[[int], None] | None = None) -> list[dict]:
    """One timeline per (seed, target): its dict plus `seed` and `target`.

    `on_batch(n)` is called after each compiled call with the n runs it finished (a progress line).
    """
    pipe, labels, go = make_runner(cfg, numerics, steps)
    users = jnp.asarray(np.stack([pipe.user_input(t) for t in targets]))
    rows = []
    for i in range(0, len(seeds), batch):
        chunk = list(seeds[i:i + batch])
        pad = chunk + [chunk[-1]] * (batch - len(chunk)) if len(seeds) > batch else chunk
        counts, small = go(jax.vmap(jax.random.PRNGKey)(jnp.asarray(pad)), users)
        counts = np.asarray(counts)
        small = {k[:-2]: np.asarray(v) for k, v in small.items()}
        for a, seed in enumerate(chunk):
            for b, target in enumerate(targets):
                sp = {k: v[a, b] for k, v in small.items()}
                tl = timeline(sp, pipe.classes, None, pipe.classifier_out, cfg.run.peak_min, counts=counts[a, b])
                rows.append({"seed": int(seed), "target": target, **_flat(tl)})
        if on_batch is not None:
            on_batch(len(chunk) * len(targets))
    return rows


def _flat(tl: dict) -> dict:
    steps = tl["visit_steps"]
    return {"final_selection": tl["final_selection"], "visited": tl["visited"],
            "actor_output": tl["actor_output"], "first_dnf_spike_step": tl["first_dnf_spike_step"],
            "peak_formed_step": tl["peak_formed_step"], "peak_location": tl["peak_location"],
            "first_classification_step": (tl["first_classification"] or {}).get("step"),
            "first_cod_step": tl["cod_steps"][0] if tl["cod_steps"] else None,
            "n_cod": len(tl["cod_steps"]), "second_peak_step": steps[1] if len(steps) > 1 else None,
            "cos_step": tl["cos_step"], "eb2_onset_step": tl["eb2_onset_step"]}


def _dist(values) -> str:
    """Median [quartiles] (n) of the values given; the quartiles from stats.MIN_N values on."""
    from neurojax.experiments.stats import MIN_N

    v = np.array([x for x in values if x is not None], float)
    if not v.size:
        return "-"
    q = np.percentile(v, [25, 50, 75])
    spread = f" [{q[0]:.0f}-{q[2]:.0f}]" if v.size >= MIN_N else ""
    return f"{q[1]:.0f}{spread} (n={v.size})"


def reached(row: dict) -> bool:
    """A home-pose run's success: the last peak on the target and the EB1 CoS fired."""
    return row["final_selection"] == row["target"] and row["cos_step"] is not None


def table(rows: list[dict], targets) -> str:
    """Markdown: per target the final-selection rate, expected actor output rate and event steps."""
    from neurojax.experiments.stats import rate_ci

    head = "| target | final = target | CoS | " + " | ".join(EVENTS) + " |"
    lines = [head, "|" + "---|" * (3 + len(EVENTS))]
    for t in list(targets) + ["all"]:
        rs = [r for r in rows if t in ("all", r["target"])]
        hits = [reached(r) for r in rs]
        ok, est = sum(hits), rate_ci(hits)
        ci = f" [{est.lo:.0%}, {est.hi:.0%}]" if est.lo == est.lo else ""
        cos = sum(r["cos_step"] is not None for r in rs)
        lines.append(f"| {t} | {ok}/{len(rs)} = {ok / max(len(rs), 1):.0%}{ci} | "
                     f"{cos}/{len(rs)} | " + " | ".join(_dist(r[e] for r in rs) for e in EVENTS) + " |")
    lines.append("| paper (on chip) | | | " + " | ".join(PAPER[e] for e in EVENTS) + " |")
    return "\n".join(lines)


def divergence(fixed: list[dict], floats: list[dict]) -> dict:
    """Where the float timeline departs from the fixed one, per event: share of runs that differ."""
    out = {}
    for e in EVENTS + ("final_selection",):
        pairs = [(a[e], b[e]) for a, b in zip(fixed, floats)]
        diff = [(x, y) for x, y in pairs if x != y]
        d = [abs(x - y) for x, y in diff if isinstance(x, int) and isinstance(y, int)]
        out[e] = {"differ": len(diff), "of": len(pairs), "median_abs_shift": float(np.median(d)) if d else 0.0}
    return out


def write(rows: list[dict], out: Path, name: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(rows, indent=1) + "\n")
