"""Automatic tuning of config keys: a diagonal-Gaussian evolution strategy over bounded integer/float keys.

`tune(objective, space, generations, popsize, seed)` is a (mu/mu_w, lambda) evolution strategy with
a diagonal covariance (a separable CMA-ES without the evolution paths): each generation draws
`popsize` points from N(mean, diag(sigma^2)) in the unit cube of the space, clips them to the
bounds, rounds integer keys, ranks them by the objective (larger is better; tuples compare
lexicographically, so (rate, -spikes) breaks ties by fewer spikes), and moves the mean to the
weighted mean of the best `mu`, sigma towards their weighted spread. Everything random comes from
`np.random.default_rng(seed)`, and evaluations are memoised by point, so a run is a pure function of
its arguments and a deterministic objective; a resumed run replays the recorded evaluations
(`memo`) and continues where it stopped.

`HomeObjective` is the pipeline's objective: home-pose runs of every point on fixed trials
(seeds x targets) through `neurojax.sweeps.scan.HomeScan` (batched, one compiled program per structure
group, shared across generations), scored (final_selection_rate, -spikes_per_step).
`RobotObjective` scores closed-loop robot trials through `neurojax.sweeps.scan.robot_chunk_runner`
(on MJX a generation's points of one structure run as one vmapped program), scored `robot_score`.
`write_tuned_config` writes the best point as a config that `extends` paper.toml and lists only the
tuned values, each commented "tuned: was X". docs/tuning.md.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

Score = Any   # a float, or a tuple of floats compared lexicographically; larger is better


class Param(NamedTuple):
    """One tuned key and its inclusive bounds; `integer` keys take integer values only."""
    key: str
    lo: float
    hi: float
    integer: bool


class TuneResult(NamedTuple):
    """The best point found (key -> value), its score, one record per generation, the memo of all
    evaluations (point tuple -> score) and how many objective evaluations this call made."""
    best: dict
    best_score: Score
    history: list
    memo: dict
    evaluations: int


def parse_space(texts: Sequence[str]) -> list[Param]:
    """"key=lo:hi" texts -> Params (both bounds integers: an integer key, else a float key)."""
    from neurojax.sweeps.scan import parse_random
    space = []
    for t in texts:
        key, lo, hi = parse_random(t.replace("--random", "--space"))
        space.append(Param(key, lo, hi, isinstance(lo, int) and isinstance(hi, int)))
    keys = [p.key for p in space]
    if len(set(keys)) != len(keys):
        raise ValueError(f"a key is tuned twice: {keys}")
    if not space:
        raise ValueError("nothing to tune: give --space key=lo:hi")
    return space


def _decode(space: Sequence[Param], x: np.ndarray) -> tuple:
    """Unit-cube coordinates float[d] -> the point's values (clipped; integers rounded)."""
    out = []
    for p, xi in zip(space, np.clip(x, 0.0, 1.0)):
        v = p.lo + float(xi) * (p.hi - p.lo)
        out.append(int(min(max(round(v), p.lo), p.hi)) if p.integer else float(f"{min(max(v, p.lo), p.hi):.6g}"))
    return tuple(out)


def _encode(space: Sequence[Param], values: Sequence[float]) -> np.ndarray:
    return np.array([(v - p.lo) / (p.hi - p.lo) if p.hi > p.lo else 0.5 for p, v in zip(space, values)])


def _as_score(s) -> Score:
    return tuple(float(v) for v in s) if isinstance(s, (list, tuple)) else float(s)


def _rank_key(s: Score):
    """Sort key of a score (NaN ranks last)."""
    t = s if isinstance(s, tuple) else (s,)
    return tuple(-math.inf if v != v else v for v in t)


def _best(order: dict, memo: dict) -> tuple:
    """The best point of `order` by score; ties: the earliest."""
    pts = list(order)
    return pts[min(range(len(pts)), key=lambda i: (tuple(-v for v in _rank_key(memo[pts[i]])), i))]


def tune(objective: Callable[[list[dict]], Sequence[Score]], space: Sequence[Param], generations: int,
         popsize: int, seed: int, *, init: dict | None = None, mu: int | None = None, sigma0: float = 0.3,
         memo: dict | None = None, callback: Callable[[dict], None] | None = None) -> TuneResult:
    """Maximise `objective` over `space` with a diagonal-Gaussian (mu/mu_w, lambda) evolution strategy.

    Args:
      objective: list of points (dicts key -> value) -> one score per point (float or tuple of
        floats, larger better; NaN worst). Called once per generation with the points not yet
        evaluated (memoised by value), so it must be deterministic for the run to be.
      space: the Params; values stay within [lo, hi] (integers rounded).
      generations, popsize: lambda = popsize points per generation.
      seed: seed of `np.random.default_rng`; with a deterministic objective the result depends only
        on the arguments.
      init: the start mean (key -> value; default the centre of the space); generation 0 evaluates
        it as its first point, so the starting config is always among the candidates.
      mu: parents per generation (default popsize // 2); sigma0: initial step, as a fraction of each
        key's range.
      memo: point tuple (values in `space` order) -> score of earlier evaluations (a resumed run).
      callback: called with each generation's record (e.g. to write progress).
    Returns: TuneResult; the best point is the best of all points drawn (ties: the earliest); each
      history record holds the generation's points, scores, mean, sigma, the best so far and `new`,
      the number of points the objective evaluated (0 for a replayed generation).
    """
    space = list(space)
    if generations < 1 or popsize < 2:
        raise ValueError(f"need generations >= 1 and popsize >= 2, got {generations}, {popsize}")
    for p in space:
        if not p.hi >= p.lo:
            raise ValueError(f"{p.key}: bounds {p.lo}:{p.hi} have hi < lo")
    d = len(space)
    mu = int(mu or max(1, popsize // 2))
    if not 1 <= mu <= popsize:
        raise ValueError(f"mu must be in 1..popsize, got {mu}")
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w = w / w.sum()
    rng = np.random.default_rng(seed)
    # a floor on sigma keeps every integer key able to move by one step
    floor = np.array([0.5 / (p.hi - p.lo) if p.integer and p.hi > p.lo else 1e-3 for p in space])
    mean = _encode(space, [init[p.key] for p in space]) if init else np.full(d, 0.5)
    mean = np.clip(mean, 0.0, 1.0)
    sigma = np.maximum(np.full(d, float(sigma0)), floor)
    memo = {tuple(k): _as_score(v) for k, v in (memo or {}).items()}
    order: dict[tuple, None] = {}             # points of this run in order of first draw (earliest-best rule)
    history, n_eval = [], 0
    keys = [p.key for p in space]
    for g in range(generations):
        z = rng.standard_normal((popsize, d))
        x = mean + sigma * z
        if g == 0:
            x[0] = mean
        pts = [_decode(space, xi) for xi in x]
        x = np.stack([_encode(space, v) for v in pts])   # the coordinates actually evaluated
        new = [v for v in dict.fromkeys(pts) if v not in memo]
        if new:
            scores = list(objective([dict(zip(keys, v)) for v in new]))
            if len(scores) != len(new):
                raise ValueError(f"objective returned {len(scores)} scores for {len(new)} points")
            for v, s in zip(new, scores):
                memo[v] = _as_score(s)
            n_eval += len(new)
        order.update(dict.fromkeys(pts))
        scores = [memo[v] for v in pts]
        rank = sorted(range(popsize), key=lambda i: (tuple(-v for v in _rank_key(scores[i])), i))  # ties: by index
        elite = x[rank[:mu]]
        old = mean
        mean = w @ elite
        spread = np.sqrt(w @ (elite - old) ** 2)
        sigma = np.clip(0.5 * sigma + 0.5 * spread, floor, 0.5)
        best_v = _best(order, memo)
        rec = {"generation": g, "points": [dict(zip(keys, v)) for v in pts],
               "scores": [list(s) if isinstance(s, tuple) else s for s in scores],
               "new": len(new), "mean": dict(zip(keys, _decode(space, mean))),
               "sigma": [float(s) for s in sigma],
               "best": dict(zip(keys, best_v)),
               "best_score": list(memo[best_v]) if isinstance(memo[best_v], tuple) else memo[best_v]}
        history.append(rec)
        if callback is not None:
            callback(rec)
    best_v = _best(order, memo)
    return TuneResult(dict(zip(keys, best_v)), memo[best_v], history, memo, n_eval)


# ------------------------------------------------------------------------------------ pipeline
def config_values(space: Sequence[Param], config=None, sets: Sequence[str] = ()) -> dict:
    """The values the (raw TOML) config gives the tuned keys, after `sets`."""
    from neurojax.engine import config as nconfig
    import tomllib
    path = Path(config) if config else nconfig.config_dir() / "paper.toml"
    table = nconfig.apply_overrides(tomllib.loads(path.read_text()), list(sets))
    out = {}
    for p in space:
        node = table
        for part in p.key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise ValueError(f"{p.key}: not in {path}")
            node = node[part]
        out[p.key] = node
    return out


def check_space(space: Sequence[Param], config=None, sets: Sequence[str] = ()) -> None:
    """Load the config at each key's lo and hi (config validation: a bad key or a value outside the
    hardware's integer range raises a ValueError naming it) before anything runs. Only pipeline keys
    are tuned: tuned.toml extends the pipeline config (robot-mode camera/DVS/robot keys are fixed with --set)."""
    from neurojax.paper import load_config
    from neurojax.sweeps.scan import FIXED_RUN_KEYS, WORLD_KEYS
    for p in space:
        if p.key in FIXED_RUN_KEYS or p.key.startswith(WORLD_KEYS):
            raise ValueError(f"{p.key} cannot be tuned (run/camera/DVS/robot key; tuned.toml holds pipeline "
                             "keys only; in --mode robot fix camera/DVS/robot keys with --set)")
        for v in (p.lo, p.hi):
            try:
                load_config(config, list(sets) + [f"{p.key}={json.dumps(v)}"])
            except ValueError as err:
                raise ValueError(f"--space {p.key}={p.lo}:{p.hi}: {err}") from None


def home_score(row: dict) -> tuple[float, float]:
    """(final_selection_rate, -spikes_per_step): the tuner maximises the rate, then fewer spikes."""
    return (float(row["final_selection_rate"]), -float(row["spikes_per_step"]))


def robot_score(row: dict) -> tuple[float, float]:
    """(servo_success_rate + servo_success_rate_4mm, -offset_success_mm) of a robot row: the two servo
    goals, the paper's perimeter rule and the 4 mm rule, counted together; then a smaller offset of the
    successes. With no success the offset is NaN, which the ES ranks last among equal success counts."""
    return (float(row["servo_success_rate"]) + float(row["servo_success_rate_4mm"]),
            -float(row["offset_success_mm"]))


class _Objective:
    """Points -> scores for `tune`: a subclass's `evaluate` gives each point's metrics row (kept in
    `rows`, point tuple -> row) and its `score` turns a row into the ES's score."""

    def _keep(self, points: Sequence[dict], rows: Sequence[dict]) -> list[dict]:
        for p, r in zip(points, rows):
            self.rows[tuple(p[k] for k in self.keys)] = r
        return list(rows)

    def __call__(self, points: Sequence[dict]) -> list:
        return [self.score(r) for r in self.evaluate(points)]


class HomeObjective(_Objective):
    """Points -> `home_score` of home-pose runs on fixed trials, batched through `scan.HomeScan`.

    Compiled programs are kept across calls (per structure group), and each evaluated point's row
    (`scan.summarize_home`'s metrics) is kept in `rows` (point tuple -> row).
    """

    def __init__(self, keys: Sequence[str], trials, *, config=None, sets: Sequence[str] = (), chunk: int = 1,
                 numerics: str | None = None):
        from neurojax.sweeps import scan
        self.keys, self.trials, self.config, self.sets = list(keys), trials, config, list(sets)
        self.chunk, self.numerics = chunk, numerics
        self.timing = scan.Timing()
        self.rows: dict[tuple, dict] = {}
        self._fns: dict = {}

    def evaluate(self, points: Sequence[dict]) -> list[dict]:
        """The metrics row of each point (one HomeScan over the points; compiled programs reused)."""
        from neurojax.sweeps import scan
        items = [{"point": i, **p} for i, p in enumerate(points)]
        runner = scan.HomeScan(self.keys, items, self.trials, config=self.config, sets=self.sets,
                               chunk=self.chunk, energy_steps=0, numerics=self.numerics)
        runner._fns = self._fns   # the compile cache: same trials and chunk, so same shapes per group
        rows = runner.run_chunk(runner.ordered(items))
        rows = {r_it["point"]: r for r_it, r in zip(runner.ordered(items), rows)}
        t = runner.timing
        for f in ("compile_s", "run_s", "point_trials", "compiles", "build_s", "metrics_s"):
            setattr(self.timing, f, getattr(self.timing, f) + getattr(t, f))
        self.timing.steps = t.steps
        return self._keep(points, [rows[i] for i in range(len(items))])

    score = staticmethod(home_score)


class RobotObjective(_Objective):
    """Points -> `robot_score` of closed-loop trials (seeds x targets) through `scan.robot_chunk_runner`.

    `build_env(overrides)` makes a point's Env (`scan.robot_env_builder`). The points of one call run
    `chunk` at a time; on MJX each chunk's points of one structure are one vmapped program, padded to
    `chunk` points so every call has one program shape.
    """

    def __init__(self, keys: Sequence[str], build_env: Callable, seeds: Sequence[int], targets: Sequence[str], *,
                 chunk: int):
        from neurojax.sweeps import scan
        if chunk < 1:
            raise ValueError(f"--chunk must be >= 1, got {chunk}")
        self.keys, self.chunk = list(keys), int(chunk)
        self.timing = scan.Timing()
        self.rows: dict[tuple, dict] = {}
        self._run = scan.robot_chunk_runner(self.keys, build_env, seeds, targets, timing=self.timing,
                                            pad_to=self.chunk)

    def evaluate(self, points: Sequence[dict]) -> list[dict]:
        """The metrics row of each point (`robot_chunk_runner`'s), `chunk` points per call."""
        points = list(points)
        rows = [r for lo in range(0, len(points), self.chunk) for r in self._run(points[lo:lo + self.chunk])]
        return self._keep(points, rows)

    score = staticmethod(robot_score)


def per_target(row: dict, targets: Sequence[str]) -> dict[str, float]:
    """Final-selection rate per target from a row's `final_selections` (seed-major, target-minor)."""
    sel = row["final_selections"]
    out = {}
    for j, g in enumerate(targets):
        hits = [s == g for s in sel[j::len(targets)]]
        out[g] = sum(hits) / len(hits) if hits else float("nan")
    return out


# ------------------------------------------------------------------------------------ tuned TOML
def _fmt(v) -> str:
    return json.dumps(v) if not isinstance(v, float) else repr(v)


def write_tuned_config(best: dict, path: str | Path, config=None, header: str = "") -> Path:
    """Write a config that extends `config` (default the shipped paper.toml) and lists only the `best` values
    that differ from it, each commented with the value it replaces; checked to load as the overrides do."""
    from neurojax.engine import config as nconfig
    from neurojax.paper import load_config
    src = Path(config) if config else nconfig.config_dir() / "paper.toml"
    base = nconfig.read_table(src)
    shipped = src.resolve() == (nconfig.config_dir() / src.name).resolve()
    sections: dict[str, list[str]] = {}
    for key, value in best.items():
        *table, name = key.split(".")
        old = base
        for part in key.split("."):
            old = old.get(part) if isinstance(old, dict) else None
        if old != value:
            was = "unset" if old is None else _fmt(old)
            sections.setdefault(".".join(table), []).append(f"{name} = {_fmt(value)}  # tuned: was {was}")
    lines = [header.rstrip()] if header else []
    lines.append(f"extends = {json.dumps(src.name if shipped else str(src.resolve()))}")
    for table, entries in sections.items():
        lines += ["", f"[{table}]", *entries] if table else entries
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    want = load_config(src, [f"{k}={json.dumps(v)}" for k, v in best.items()])
    if load_config(path) != want:
        raise ValueError(f"{path}: written config differs from {src} with the tuned overrides")
    return path
