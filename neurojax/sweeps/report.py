"""Reports of `neurojax trials` folders: the paper-comparison table, per target, and paired comparisons.

`load_run(folder)` reads records.csv (and meta.json / summary.json) and recomputes the summary from
the records alone (`trials.summarize`), so a printed table never depends on a hand-edited
summary.json. Records older than the outline and 4 mm rules get those two fields derived from their
contact points with the geometry of the folder's own configs (`closed_loop.strict_successes`, the
same function the records use). `report_text` is the table `neurojax report` prints (plain or
Markdown); `paired` and `paired_text` compare two runs of the same trials with McNemar's exact test.
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

RULE_TEXT = {"servo_success_rate": "servo success: plug footprint on the target's perimeter (paper's rule)",
             "servo_success_rate_outline": "servo success: plug centre inside the target's painted outline",
             "servo_success_rate_4mm": "servo success: plug centre within {r:g} mm of the target's centre"}
SHORT_RULE = {"servo_success_rate": "perimeter (paper)", "servo_success_rate_outline": "outline",
              "servo_success_rate_4mm": "{r:g} mm", "insertion": "inserted"}
OUTCOMES = ("success", "wrong socket", "off any socket", "no contact")
# summary.json keys not recomputed from records: the command's own, and the paper's figures (configs/)
CLI_KEYS = ("meta", "energy_note", "provenance", "seed_set", "success_radius_mm", "paper_simulated")



@dataclasses.dataclass(frozen=True)
class Run:
    """One trials folder: its records (with all three rule fields), the summary recomputed from them,
    its meta and provenance (None for folders that predate provenance)."""
    path: Path
    records: tuple[dict, ...]
    summary: dict
    meta: dict
    provenance: dict | None
    derived_rules: bool          # the outline / radius fields were derived from the contact points
    success_radius_mm: float


def read_meta(folder: Path) -> dict:
    """The sweep's arguments: meta.json, else the copy in summary.json, else {}."""
    if (folder / "meta.json").is_file():
        return json.loads((folder / "meta.json").read_text())
    if (folder / "summary.json").is_file():
        return dict(json.loads((folder / "summary.json").read_text()).get("meta") or {})
    return {}


def _path_or_none(value: Any) -> Path | None:
    return Path(value) if value not in (None, "", "None") else None


def strict_geometry(meta: Mapping) -> tuple[Any, float]:
    """(outlines mm f64[4, k, 2] in SOCKETS order, success radius mm) of the configs a folder used."""
    from neurojax.experiments.home_pose import RIGS, load_rig
    from robot import arm as rarm
    from robot import socketboard
    rig = load_rig(RIGS[meta.get("rig", "full")], list(meta.get("rig_set", [])))
    rcfg = rarm.load_config(_path_or_none(meta.get("robot_config")), list(meta.get("robot_set", [])))
    return socketboard.socket_outlines(rig.scene) * 1e3, rcfg.controller.success_radius * 1e3


def complete_records(records: Sequence[Mapping], outlines_mm, radius_mm: float) -> list[dict]:
    """Records with `success_outline` and `success_4mm`, derived from each contact point where absent."""
    from neurojax.experiments.closed_loop import strict_successes
    from robot.socketboard import SOCKETS
    out = []
    for r in records:
        r = dict(r)
        if "success_outline" not in r or "success_4mm" not in r:
            xy = [_float(r.get("contact_x_mm")), _float(r.get("contact_y_mm"))]
            rules = strict_successes(bool(r.get("contact")), xy, _float(r.get("offset_mm")),
                                     outlines_mm[SOCKETS.index(r["target"])], radius_mm)
            r = {**r, **rules}
        out.append(r)
    return out


def _float(v: Any) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def load_run(folder: str | Path) -> Run:
    """Read a `neurojax trials` folder and recompute its summary from records.csv."""
    from neurojax.experiments.trials import summarize
    from neurojax.sweeps import store
    folder = Path(folder)
    if not (folder / store.RECORDS).is_file():
        raise FileNotFoundError(f"{folder}: no {store.RECORDS} (give a `neurojax trials --out` folder)")
    raw = store.read_records(folder)
    if not raw:
        raise ValueError(f"{folder / store.RECORDS}: no records")
    missing = [k for k in ("trial", "seed", "target", "success", "contact") if k not in raw[0]]
    if missing:
        raise ValueError(f"{folder / store.RECORDS}: not a trials folder (records lack {', '.join(missing)})")
    meta = read_meta(folder)
    derived = any("success_outline" not in r or "success_4mm" not in r for r in raw)
    outlines, radius = strict_geometry(meta)
    records = complete_records(raw, outlines, radius)
    prov = meta.get("provenance")
    if prov is None and (folder / "summary.json").is_file():
        prov = json.loads((folder / "summary.json").read_text()).get("provenance")
    return Run(folder, tuple(records), summarize(records), meta, prov, derived, radius)


def summary_differences(committed: Any, recomputed: Any, where: str = "") -> list[str]:
    """`key: committed -> recomputed` for every value of `committed` that `recomputed` does not repeat
    exactly (NaN equals NaN). Only keys `committed` has are compared, recursively, so a summary written
    before a key existed is checked on the keys it has; the command's own keys (CLI_KEYS) are skipped."""
    if isinstance(committed, Mapping) and isinstance(recomputed, Mapping):
        out = []
        for k, v in committed.items():
            if not where and k in CLI_KEYS:
                continue
            key = f"{where}.{k}" if where else str(k)
            if k not in recomputed:
                out.append(f"{key}: {v!r} -> <absent>")
            else:
                out += summary_differences(v, recomputed[k], key)
        return out
    same = json.dumps(committed, sort_keys=True) == json.dumps(recomputed, sort_keys=True)
    return [] if same else [f"{where}: {committed!r} -> {recomputed!r}"]


# ------------------------------------------------------------------------------------ formatting
def outcome(r: Mapping) -> str:
    """One of OUTCOMES for a record (paper's rule)."""
    if r["success"]:
        return "success"
    if not r["contact"]:
        return "no contact"
    return "wrong socket" if r.get("contact_socket") else "off any socket"


def _ok(v: Any) -> bool:
    return isinstance(v, (int, float)) and v == v


def fmt_rate(cell: Mapping) -> str:
    """`50 % [44, 56]` (Wilson interval in percent), or `-` without data."""
    v, (lo, hi) = cell["value"], cell["ci95"]
    if not _ok(v):
        return "-"
    return _pct(v) + (f" [{lo * 100:.0f}, {hi * 100:.0f}]" if _ok(lo) and _ok(hi) else "")


def _pct(v: float) -> str:
    return f"{v * 100:.0f} %"


def fmt_mean(cell: Mapping, unit: str, digits: int = 1) -> str:
    """`5.4 mm [4.9, 5.9]` (t interval), or `-` without data."""
    v, (lo, hi) = cell["value"], cell["ci95"]
    if not _ok(v):
        return "-"
    ci = f" [{lo:.{digits}f}, {hi:.{digits}f}]" if _ok(lo) and _ok(hi) else ""
    return f"{v:.{digits}f} {unit}{ci}"


def table(headers: Sequence[str], rows: Sequence[Sequence[str]], markdown: bool = False) -> str:
    """Rows as a Markdown pipe table or as aligned plain text (first column left, others right)."""
    rows = [[str(c) for c in r] for r in rows]
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    w = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(headers)]
    line = lambda cells: "  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(cells))  # noqa: E731
    return "\n".join([line(headers), line(["-" * n for n in w])] + [line(r) for r in rows]).rstrip()


def _seeds_text(run: Run) -> str:
    from neurojax.experiments.seeds import seed_set
    seeds = [int(r["seed"]) for r in run.records]
    return f"seeds {min(seeds)}..{max(seeds)} ({seed_set(seeds)})"


def headline_rows(run: Run) -> list[list[str]]:
    """metric, value [CI], n, paper: the three rules, classification, offsets, time, contact, bad, energy."""
    from neurojax.paper import reference
    s, paper, r = run.summary, reference.trials(), run.success_radius_mm
    text = reference.trials_text()
    rows = [[RULE_TEXT[k].format(r=r), fmt_rate(s[k]), str(s[k]["n"]),
             _pct(paper["servo_success_rate"]) if k == "servo_success_rate" else ""]
            for k in RULE_TEXT]
    rows += [["classification in the loop", fmt_rate(s["classification_accuracy"]),
              str(s["classification_accuracy"]["n"]), _pct(paper["classification_accuracy"])],
             ["offset of the successful contacts (paper's rule)", fmt_mean(s["offset_success_mm"], "mm"),
              str(s["offset_success_mm"]["n"]), text["offset_success_mm"]],
             ["offset of all contacts", fmt_mean(s["mean_offset_mm"], "mm"), str(s["mean_offset_mm"]["n"]), ""],
             ["time to contact", fmt_mean(s["mean_time_to_contact_s"], "s"), str(s["mean_time_to_contact_s"]["n"]),
              text["mean_time_to_contact_s"]],
             ["contact", fmt_rate(s["contact_rate"]), str(s["contact_rate"]["n"]), ""],
             ["bad physics (NaN)", fmt_rate(s["bad_rate"]), str(s["bad_rate"]["n"]), ""]]
    if _ok(s["energy_mj"]["value"]):
        rows.append(["Loihi 2 energy per trial", fmt_mean(s["energy_mj"], "mJ", 0), str(s["energy_mj"]["n"]), ""])
    if _inserted_run(run):
        rows += insertion_rows(run)
    return rows


def insertion_rows(run: Run) -> list[list[str]]:
    """The insertion phase (`neurojax trials --insertion`): inserted, time, and the pushes against the
    robot config's `insertion.max_force`, for the searches and for the contact steps apart."""
    from neurojax.paper import reference
    from robot import arm as rarm
    s = run.summary
    limit = rarm.load_config(_path_or_none(run.meta.get("robot_config")),
                             list(run.meta.get("robot_set", []))).insertion.max_force
    rows = [["inserted, of the servo successes (paper's rule)", fmt_rate(s["insertion_success_rate_servo"]),
             str(s["insertion_success_rate_servo"]["n"]), reference.insertion()["inserted_of_servo_successes"]],
            ["inserted, of all trials", fmt_rate(s["insertion_success_rate"]), str(s["insertion_success_rate"]["n"]), ""],
            ["time from contact to insertion", fmt_mean(s["mean_insertion_time_s"], "s"),
             str(s["mean_insertion_time_s"]["n"]), ""]]
    for name, field in (("searches", "peak_force_n"), ("contact steps", "impact_force_n")):
        f = [v for v in (_float(r.get(field)) for r in run.records) if _ok(v)]
        over = sum(v > limit for v in f)
        rows.append([f"{name} pushing above the {limit:g} N limit (largest push)",
                     f"{over} ({max(f, default=math.nan):.1f} N)", str(len(f)), ""])
    return rows


def _inserted_run(run: Run) -> bool:
    return "insertion_success_rate_servo" in run.summary


def target_rows(run: Run) -> list[list[str]]:
    """Per target: trials, successes under each rule (k / n, %), the in-loop classification, the mean
    offset of the paper-rule successes, the insertions of the paper-rule successes (`--insertion` runs)
    and the outcome counts."""
    rows = []
    for g, cells in run.summary["by_target"].items():
        recs = [r for r in run.records if r["target"] == g]
        counts = Counter(map(outcome, recs))
        rules = [f"{round(cells[k]['value'] * cells[k]['n'])} / {cells[k]['n']} ({cells[k]['value'] * 100:.0f} %)"
                 for k in RULE_TEXT]
        cls = cells["classification_accuracy"]
        cls_text = f"{cls['value'] * 100:.0f} % (n = {cls['n']})" if cls["n"] else "-"
        off = [v for v in (_float(r.get("offset_mm")) for r in recs if r["success"]) if _ok(v)]
        off_text = f"{sum(off) / len(off):.1f} mm" if off else "-"
        ins = []
        if _inserted_run(run):
            hits = [r for r in recs if r["success"]]
            ins = [f"{sum(bool(r.get('inserted')) for r in hits)} / {len(hits)}"]
        rows.append([str(g), str(len(recs)), *rules, cls_text, off_text, *ins,
                     ", ".join(f"{counts[o]} {o}" for o in OUTCOMES[1:] if counts[o])])
    return rows


def report_text(run: Run, markdown: bool = False) -> str:
    """The paper-comparison table of one folder, the per-target table and the provenance line."""
    from neurojax.experiments.provenance import describe
    r = run.success_radius_mm
    head = f"{run.path}: {len(run.records)} trials, {_seeds_text(run)}"
    parts = [f"**{head}**" if markdown else head,
             table(["metric", "neurojax (95 % CI)", "n", "paper (sim.)"], headline_rows(run), markdown),
             table(["target", "trials", *(SHORT_RULE[k].format(r=r) for k in RULE_TEXT), "classification",
                    "offset of the successes", *(["inserted, of the successes"] if _inserted_run(run) else []),
                    "failures"],
                   target_rows(run), markdown),
             describe(run.provenance)]
    if run.derived_rules:
        parts.append("(these records predate the outline and radius rules: both derived from the contact "
                     "points with the folder's scene and robot configs)")
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------ paired
def mcnemar_p(b: int, c: int) -> float:
    """Exact two-sided McNemar p for b and c discordant pairs (binomial, p = 1/2)."""
    n, k = b + c, min(b, c)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n) if n else 1.0


@dataclasses.dataclass(frozen=True)
class Paired:
    """Two runs over the trials both hold (same trial, seed and target), rule by rule."""
    trials: tuple[int, ...]
    counts: dict            # rule -> {"both", "only_a", "only_b", "neither", "p"}
    changed: tuple[tuple[int, str, str, str, str], ...]   # (trial, target, A outcome, B outcome, B socket)


def paired(a: Run, b: Run) -> Paired:
    """Pair the trials of `a` and `b`; ValueError when they share no trial with the same seed and target."""
    from neurojax.experiments.trials import SUCCESS_RULES
    A, B = ({r["trial"]: r for r in run.records} for run in (a, b))
    common = tuple(k for k in A if k in B)
    if not common or any(A[k]["seed"] != B[k]["seed"] or A[k]["target"] != B[k]["target"] for k in common):
        raise ValueError(f"{a.path} and {b.path}: no common trials with the same seed and target")
    counts = {}
    both_inserted = all("inserted" in A[k] and "inserted" in B[k] for k in common)
    for key, field in {**SUCCESS_RULES, **({"insertion": "inserted"} if both_inserted else {})}.items():
        x = [(bool(A[k][field]), bool(B[k][field])) for k in common]
        only_a, only_b = sum(p and not q for p, q in x), sum(q and not p for p, q in x)
        counts[key] = {"both": sum(p and q for p, q in x), "only_a": only_a, "only_b": only_b,
                       "neither": sum(not p and not q for p, q in x), "p": mcnemar_p(only_a, only_b)}
    changed = tuple((k, A[k]["target"], outcome(A[k]), outcome(B[k]), B[k].get("contact_socket") or "")
                    for k in common if bool(A[k]["success"]) != bool(B[k]["success"]))
    return Paired(common, counts, changed)


def paired_text(a: Run, b: Run, markdown: bool = False) -> str:
    """The paired comparison of two folders: per rule the success counts, discordant pairs and McNemar p."""
    pr = paired(a, b)
    r = a.success_radius_mm
    n = len(pr.trials)
    rows = [[SHORT_RULE[k].format(r=r), f"{c['both'] + c['only_a']} / {n}", f"{c['both'] + c['only_b']} / {n}",
             str(c["both"]), str(c["only_a"]), str(c["only_b"]), f"{c['p']:.3f}"] for k, c in pr.counts.items()]
    head = f"paired over the {n} trials both hold: A = {a.path}, B = {b.path}"
    parts = [f"**{head}**" if markdown else head,
             table(["rule", "A", "B", "both", "only A", "only B", "McNemar p (exact)"], rows, markdown)]
    if pr.changed:
        parts.append("trials whose outcome changed (paper's rule):\n" + "\n".join(
            f"- trial {k} ({g}): A {oa} -> B {ob}{' on ' + sock if sock and ob != 'success' else ''}"
            for k, g, oa, ob, sock in pr.changed))
    return "\n\n".join(parts)
