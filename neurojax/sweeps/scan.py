"""Parameter scans: grid or random points over config keys, each run on many trials, batched.

A scan point is a set of config overrides (`{"inhibitor.to_selective": -30, ...}`). Every point
is validated and built on the host (`load_config` + `build_pipeline`: a bad key or an out-of-range
value raises a ValueError naming the key before anything is traced). Points whose networks have
the same static structure (`structure_key`: the same jaxpr of one network step, so the same
compiled program) form a group; a chunk of a group's points has its params stacked
(`jax.tree.map(stack)`) and runs as one compiled call, vmapped over points x seeds x targets:

    jax.vmap(jax.vmap(jax.vmap(trial, (None, None, None, 0)), (None, None, 0, None)), (0, 0, None, None))
    #                 targets: user one-hot              seeds: events        points: params, state

Home mode (`scan_home`): pipeline runs at the home pose; the events of each trial seed are computed
once and shared by every point and target. Only per-step summaries leave the device (selective
spikes per socket quadrant, read-out, NSM nodes, actor, spike counts per population; packed spikes
at sampled steps for the Loihi energy estimate), and `home_metrics` turns them into the row's
metrics. Robot mode (`robot_chunk_runner`): closed-loop trials through `neurojax.experiments.closed_loop.run_envs`;
on MJX a chunk's points of one structure (`closed_loop.structure_key`) are stacked environments
vmapped over points x trials, on the native backend they run one after another; `robot_trials_config`
and `robot_env_builder` make the Envs, for `neurojax scan` and `neurojax tune --mode robot` alike. docs/scan.md.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import time
import tomllib
from functools import partial
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from robot.world import RIG_SECTIONS, ROBOT_SECTIONS
from neurojax.engine import sharding
from neurojax.engine.pytree import program_key
from neurojax.engine.network import pack_spikes, unpack_spikes
from neurojax.paper.timeline import NSM_NODES

# run.* keys fixed by the scan's own arguments (trials, steps, rig): not scannable
FIXED_RUN_KEYS = {"run.target": "--targets", "run.seed": "--seed/--trials", "run.steps": "--steps",
                  "run.scene": "--rig/--set"}
WORLD_KEYS = tuple(f"{s}." for s in RIG_SECTIONS + ROBOT_SECTIONS)  # camera/DVS/robot keys: robot mode only
HOME_METRICS = ("final_selection_rate", "cos_rate", "mean_eb2_onset_step", "classification_accuracy",
                "spikes_per_step", "energy_mj")
ROBOT_METRICS = ("servo_success_rate", "servo_success_rate_outline", "servo_success_rate_4mm",
                 "classification_accuracy", "mean_offset_mm", "offset_success_mm", "mean_time_to_contact_s")


# ------------------------------------------------------------------------------------ points
def _parse_value(raw: str) -> Any:
    """A value as TOML reads it (ints stay ints, 1.5 is a float, "usb" a string); bare words stay strings."""
    try:
        return tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return raw.strip()


def _split_top(text: str) -> list[str]:
    """Split on commas outside brackets: "1,[2,3],4" -> ["1", "[2,3]", "4"]."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return parts + [cur]


def _key_value(text: str, flag: str) -> tuple[str, str]:
    if "=" not in text:
        raise ValueError(f"{flag} {text!r} must look like section.key=...")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or not raw.strip():
        raise ValueError(f"{flag} {text!r} must look like section.key=...")
    return key, raw


def parse_grid(text: str) -> tuple[str, list[Any]]:
    """"key=v1,v2,..." -> (key, [values]) (values parsed as TOML; lists in brackets)."""
    key, raw = _key_value(text, "--grid")
    values = [_parse_value(v) for v in _split_top(raw) if v.strip()]
    if not values:
        raise ValueError(f"--grid {text!r}: no values")
    return key, values


def parse_random(text: str) -> tuple[str, Any, Any]:
    """"key=lo:hi" -> (key, lo, hi); both integers: integer points, else floats."""
    key, raw = _key_value(text, "--random")
    if raw.count(":") != 1:
        raise ValueError(f"--random {text!r} must look like key=lo:hi")
    lo, hi = (_parse_value(v) for v in raw.split(":"))
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"--random {text!r}: {v!r} is not a number")
    if hi < lo:
        raise ValueError(f"--random {text!r}: hi < lo")
    return key, lo, hi


def make_points(grid: Sequence[str] = (), random: Sequence[str] = (), n_random: int = 0,
                seed: int = 0) -> tuple[list[str], list[dict]]:
    """The scan's keys and points: items {"point": i, key: value, ...} for `run_sweep`.

    grid: "key=v1,v2" texts (the Cartesian product, last key fastest); random: "key=lo:hi" texts,
    `n_random` points drawn uniformly (inclusive integer ranges when lo and hi are integers).
    """
    if grid and random:
        raise ValueError("use either --grid or --random, not both")
    if not grid and not random:
        raise ValueError("nothing to scan: give --grid key=v1,v2,... or --random key=lo:hi --points N")
    if grid:
        axes = [parse_grid(g) for g in grid]
        keys = [k for k, _ in axes]
        combos = list(itertools.product(*[v for _, v in axes]))
    else:
        if n_random < 1:
            raise ValueError(f"--random needs --points N >= 1, got {n_random}")
        axes_r = [parse_random(r) for r in random]
        keys = [k for k, _, _ in axes_r]
        rng = np.random.default_rng(seed)
        cols = [rng.integers(lo, hi + 1, n_random).tolist() if isinstance(lo, int) and isinstance(hi, int)
                else [float(f"{x:.6g}") for x in rng.uniform(lo, hi, n_random)] for _, lo, hi in axes_r]
        combos = list(zip(*cols))
    if len(set(keys)) != len(keys):
        raise ValueError(f"a key is scanned twice: {keys}")
    for k in keys:
        if k in FIXED_RUN_KEYS:
            raise ValueError(f"{k} is set by the scan's {FIXED_RUN_KEYS[k]}, not scannable")
    return keys, [{"point": i, **dict(zip(keys, c))} for i, c in enumerate(combos)]


def point_overrides(point: dict, keys: Sequence[str]) -> list[str]:
    """The config overrides "key=value" (TOML values) of one point."""
    return [f"{k}={json.dumps(point[k])}" for k in keys]


# ------------------------------------------------------------------------------------ structure
def structure_key(net) -> str:
    """A digest of everything static in `net`'s compiled step (`engine.pytree.program_key` of one
    step: params and state structure, shapes and dtypes, taps of convolutions, weight exponents, ...).

    Two networks with equal keys run the same compiled program: one's `step` with the other's
    params gives the other's results.
    """
    inputs = {k: jnp.zeros(v, bool) for k, v in net.spec.inputs.items()}
    return program_key(net.step, net.params, net.state, inputs)


def _stack(trees):
    return jax.tree.map(lambda *a: jnp.stack(a), *trees)


# ------------------------------------------------------------------------------------ home mode
class HomeTrials(NamedTuple):
    """The trials every point of a home scan runs: seeds x targets."""
    seeds: tuple[int, ...]
    targets: tuple[str, ...]
    events: np.ndarray   # bool[S, T, H, W] input events per seed (shared by points and targets)
    labels: np.ndarray   # int[H, W] socket quadrant of each field pixel at home


def make_home_trials(rig, seeds: Sequence[int], targets: Sequence[str], steps: int, shape=(80, 80),
                     cache: str | Path | None = None) -> HomeTrials:
    """Events at the home pose for each seed (computed once; `cache`: an .npz reused when its seeds,
    steps and rig match)."""
    from neurojax.experiments import home_pose as home
    seeds, targets = tuple(int(s) for s in seeds), tuple(targets)
    rig_id = hashlib.sha256(repr(rig).encode()).hexdigest()[:16]
    if cache is not None and Path(cache).is_file():
        d = np.load(cache)
        if (tuple(d["seeds"]) == seeds and int(d["steps"]) == steps and "rig" in d.files
                and str(d["rig"]) == rig_id):
            ev = np.unpackbits(d["packed"], axis=-1, count=shape[0] * shape[1]).astype(bool)
            return HomeTrials(seeds, targets, ev.reshape(len(seeds), steps, *shape), socket_labels(rig, shape))
    fn = jax.jit(home.make_home_events(rig), static_argnums=1)
    ev = np.stack([np.asarray(fn(jax.random.PRNGKey(s), steps)) for s in seeds])
    if cache is not None:
        Path(cache).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(cache, seeds=np.array(seeds), steps=steps, rig=rig_id,
                            packed=np.packbits(ev.reshape(len(seeds), steps, -1), axis=-1))
    return HomeTrials(seeds, targets, ev, socket_labels(rig, shape))


def socket_labels(rig, shape):
    from neurojax.experiments.home_pose import socket_labels as labels
    return labels(rig, shape)


def _home_trial(net, onehot, pops, cls_out, pack, params, state, events, user):
    """One home-pose trial of one point (pure; vmapped). events bool[T, H, W]; user bool[n_classes].

    Returns per-step summaries [T, ...]: sel int32[4] selective spikes per socket quadrant, cls
    bool[n] read-out spikes, nsm bool[6] (NSM_NODES), actor bool[5], count int32[n_pops] spikes per
    population and, with `pack`, packed uint8 spikes of every population (in `pops` order).
    """
    contact = jnp.zeros((1,), bool)

    def body(s, ev):
        s, _ = net.step(params, s, {"events": ev, "user": user, "contact": contact})
        sp = {k: v.reshape(-1) for k, v in s.spikes.items()}
        out = {"sel": sp["selective"].astype(jnp.int32) @ onehot, "cls": sp[cls_out],
               "nsm": jnp.concatenate([sp[k] for k in NSM_NODES]), "actor": sp["actor"],
               "count": jnp.stack([sp[k].sum(dtype=jnp.int32) for k in pops])}
        if pack:
            out["packed"] = pack_spikes(sp, pops)
        return s, out

    return jax.lax.scan(body, state, events)[1]


def batched_home(net, labels: np.ndarray, classifier_out: str, pack: bool) -> Callable:
    """jit(points x seeds x targets) of `_home_trial` for networks of `net`'s structure.

    Call as f(params[P], state[P], events bool[S, T, H, W], users bool[G, n]) -> summaries [P, S, G, T, ...].
    """
    n_lab = int(labels.max()) + 1
    onehot = jnp.asarray(np.eye(n_lab, dtype=np.int32)[labels.reshape(-1)])
    trial = partial(_home_trial, net, onehot, tuple(net.spec.populations), classifier_out, pack)
    f = jax.vmap(trial, (None, None, None, 0))
    f = jax.vmap(f, (None, None, 0, None))
    return jax.jit(jax.vmap(f, (0, 0, None, None)))


def home_metrics(out: dict[str, np.ndarray], classes: Sequence[str], peak_min: int, settle: int = 3) -> dict:
    """One trial's timeline numbers from its per-step summaries (host numpy; 1-based steps).

    The read-out rules of `neurojax.paper.timeline` (settled peaks, final selection, CoS, EB2 onset,
    classification scoring), the ones `timeline` and the trial records use.
    """
    from neurojax.paper import timeline as tl
    sel, cls, nsm = out["sel"], out["cls"], out["nsm"]
    where = tl.peak_sockets(sel, peak_min)
    visited, visit_steps = tl.settled_peaks(where, classes, settle)
    node = {k: nsm[:, i] for i, k in enumerate(NSM_NODES)}
    cos = tl.first(node["eb1_cos"])
    onset = tl.eb2_onset(node["eb2_intention"], cos)
    answers = [{"step": int(t) + 1, "class": classes[int(cls[t].argmax())]} for t in np.flatnonzero(cls.any(axis=1))]
    seen = tl.seen_sockets(where, visited, visit_steps, classes)
    guesses, correct = tl.score_classifications(answers, seen, classes, onset)
    return {"final_selection": tl.final_selection(where, visited, classes), "visited": visited, "cos_step": cos,
            "eb2_onset_step": onset, "n_classifications": len(guesses), "n_correct": correct,
            "spikes_per_step": float(out["count"].sum(1).mean())}


def _mean(xs) -> float:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else float("nan")


def summarize_home(trials: list[dict], targets: Sequence[str]) -> dict:
    """A point's row from its trials' `home_metrics` (trials in seed-major, target-minor order)."""
    from neurojax.experiments import stats
    hits = [t["final_selection"] == g for t, g in zip(trials, targets)]
    n_cls = sum(t["n_classifications"] for t in trials)
    lo, hi = stats.wilson_ci(sum(hits), len(hits))
    return {"trials": len(trials),
            "final_selection_rate": sum(hits) / len(hits), "final_selection_ci95": [lo, hi],
            "cos_rate": float(np.mean([t["cos_step"] is not None for t in trials])),
            "mean_cos_step": _mean(t["cos_step"] for t in trials),
            "eb2_rate": float(np.mean([t["eb2_onset_step"] is not None for t in trials])),
            "mean_eb2_onset_step": _mean(t["eb2_onset_step"] for t in trials),
            "classification_accuracy": sum(t["n_correct"] for t in trials) / n_cls if n_cls else float("nan"),
            "n_classifications": n_cls,
            "spikes_per_step": _mean(t["spikes_per_step"] for t in trials),
            "final_selections": [t["final_selection"] or "" for t in trials]}


@dataclasses.dataclass
class Timing:
    """Wall time of a scan's compiled calls (compile apart) and the point-trials they ran."""
    compile_s: float = 0.0
    run_s: float = 0.0
    point_trials: int = 0      # real (unpadded) points x trials run
    steps: int = 0
    compiles: int = 0
    build_s: float = 0.0       # host: configs, pipelines, structure keys
    events_s: float = 0.0
    metrics_s: float = 0.0     # host: metrics and energy

    def rate(self) -> float:
        """points x trials per second of compiled run time."""
        return self.point_trials / self.run_s if self.run_s else float("nan")

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["point_trials_per_s"] = self.rate()
        d["point_trial_steps_per_s"] = self.rate() * self.steps
        return d


class HomeScan:
    """A home-pose scan: the points' configs, structure groups, the shared trials and a compile cache.

    `trials` may be set after construction (validate and group first, then compute the events).
    `run_chunk(items)` (for `sweep.run_sweep`) runs a list of points, group by group, padding each
    group's batch to `chunk` points so every structure compiles once.
    """

    def __init__(self, keys: Sequence[str], points: Sequence[dict], trials: HomeTrials | None = None, *, config=None,
                 sets: Sequence[str] = (), chunk: int = 4, energy_steps: int = 0, numerics: str | None = None):
        from neurojax.paper import build_pipeline, load_config
        t0 = time.monotonic()
        self.keys, self.trials, self.chunk = list(keys), trials, max(1, int(chunk))
        self.config, self.sets, self.numerics = config, list(sets), numerics
        self.energy_steps = int(energy_steps)
        self.timing = Timing()
        for k in self.keys:
            if k.startswith(WORLD_KEYS):
                raise ValueError(f"{k}: home scans share one event stream; camera/DVS/robot keys scan "
                                 "only in --mode robot")
        self.cfgs = {}
        for p in points:   # validate every point before anything is built or traced
            try:
                self.cfgs[p["point"]] = load_config(config, self.sets + point_overrides(p, self.keys))
            except ValueError as err:
                raise ValueError(f"scan point {p['point']} ({', '.join(point_overrides(p, self.keys))}): "
                                 f"{err}") from None
        self._build = lambda i: build_pipeline(self.cfgs[i], numerics=numerics)
        self.group = {}
        self._rep, self._fns, self._energy = {}, {}, {}
        for p in points:
            pipe = self._build(p["point"])
            key = structure_key(pipe.net)
            self.group[p["point"]] = key
            self._rep.setdefault(key, pipe)
        self.timing.build_s = time.monotonic() - t0

    def ordered(self, points: Sequence[dict]) -> list[dict]:
        """The points grouped by structure (groups in order of first appearance), for chunking."""
        order = {k: i for i, k in enumerate(dict.fromkeys(self.group[p["point"]] for p in points))}
        return sorted(points, key=lambda p: (order[self.group[p["point"]]], p["point"]))

    @property
    def n_groups(self) -> int:
        return len(self._rep)

    def _fn(self, key: str, params, state, events, users):
        if key not in self._fns:
            rep = self._rep[key]
            f = batched_home(rep.net, self.trials.labels, rep.classifier_out, self.energy_steps > 0)
            t0 = time.monotonic()
            self._fns[key] = f.lower(params, state, events, users).compile()
            self.timing.compile_s += time.monotonic() - t0
            self.timing.compiles += 1
        return self._fns[key]

    def run_points(self, ids: Sequence[int]) -> tuple[list, dict]:
        """Run points `ids` (one structure group) in one compiled call: their pipelines and summaries
        (numpy [P, S, G, T, ...]); the batch is padded to `chunk` points by repeating the last."""
        keys = {self.group[i] for i in ids}
        if len(keys) != 1:
            raise ValueError(f"points {list(ids)} span {len(keys)} structure groups; run each group alone")
        pipes = [self._build(i) for i in ids]
        pad = pipes + [pipes[-1]] * (max(self.chunk, len(pipes)) - len(pipes))
        params = _stack([p.net.params for p in pad])
        state = _stack([p.net.state for p in pad])
        events = jnp.asarray(self.trials.events)
        users = jnp.asarray(np.stack([pipes[0].user_input(t) for t in self.trials.targets]))
        (params, state), _ = sharding.shard_batch((params, state))  # points spread over all devices
        fn = self._fn(keys.pop(), params, state, events, users)
        t0 = time.monotonic()
        out = jax.block_until_ready(fn(params, state, events, users))
        self.timing.run_s += time.monotonic() - t0
        self.timing.point_trials += len(ids) * len(self.trials.seeds) * len(self.trials.targets)
        self.timing.steps = int(self.trials.events.shape[1])
        return pipes, {k: np.asarray(v)[:len(ids)] for k, v in out.items()}

    def run_chunk(self, items: Sequence[dict]) -> list[dict]:
        """`sweep.run_sweep`'s run_chunk: one row (metrics) per point item, in order."""
        rows = {}
        by_group: dict[str, list[int]] = {}
        for it in items:
            by_group.setdefault(self.group[it["point"]], []).append(it["point"])
        targets = [g for _ in self.trials.seeds for g in self.trials.targets]
        for key, ids in by_group.items():
            for lo in range(0, len(ids), self.chunk):
                part = ids[lo:lo + self.chunk]
                pipes, out = self.run_points(part)
                t0 = time.monotonic()
                for j, (i, pipe) in enumerate(zip(part, pipes)):
                    trials = [home_metrics({k: v[j, s, g] for k, v in out.items()}, pipe.classes,
                                           self.cfgs[i].run.peak_min)
                              for s in range(len(self.trials.seeds)) for g in range(len(self.trials.targets))]
                    row = summarize_home(trials, targets)
                    row["energy_mj"] = (self._energy_mj_for(key, pipe, out["packed"][j])
                                        if self.energy_steps > 0 else float("nan"))
                    row["group"] = key
                    rows[i] = row
                self.timing.metrics_s += time.monotonic() - t0
        return [rows[it["point"]] for it in items]

    def _energy_mj_for(self, key: str, pipe, packed: np.ndarray) -> float:
        """Mean Loihi 2 energy per trial (mJ) of a point from its packed spikes [S, G, T, nbytes].

        `energy_per_trial` costs each step on its own, so every k-th step is costed (about
        `energy_steps` per trial), all trials of the point in one call, and the sum scaled by k.
        """
        from neurojax.loihi.report import energy_per_trial
        from neurojax.experiments.closed_loop import make_energy_model
        if key not in self._energy:
            self._energy[key] = make_energy_model(self._rep[key].net)
        em = self._energy[key]
        S, G, T, _ = packed.shape
        k = max(1, -(-T // self.energy_steps))
        idx = np.arange(k - 1, T, k)
        spikes = {p: v.reshape((-1,) + v.shape[3:]) for p, v in unpack(pipe, packed[:, :, idx]).items()}
        total = energy_per_trial(pipe.net, spikes, em.hw, em.calibration, em.partition)
        return total * (T / idx.size) / (S * G)


def unpack(pipe, packed: np.ndarray) -> dict[str, np.ndarray]:
    """uint8[..., nbytes] packed spikes of `_home_trial` -> population -> bool[..., *shape]."""
    return unpack_spikes(pipe.net.spec, tuple(pipe.net.spec.populations), packed)


# ------------------------------------------------------------------------------------ robot mode
def robot_trials_config(backend: str = "auto", rig: str = "auto", time_limit_s: float = 60.0, config=None,
                        sets: Sequence[str] = (), numerics: str | None = None):
    """The `TrialsConfig` of a robot sweep: backend and rig resolved ("auto" as in `neurojax trials`), the
    fixed `sets` routed to the pipeline, robot and rig configs, each config loaded once so that a bad
    `--set` raises a ValueError naming it before any Env is built or traced."""
    from neurojax.experiments.home_pose import RIGS, load_rig
    from neurojax.experiments.trials import Overrides, TrialsConfig, pick_backend, pick_rig
    from neurojax.paper import load_config
    from robot import arm as rarm
    backend = pick_backend(backend)
    rig = pick_rig(rig, backend)
    routed = Overrides.route(sets)
    try:
        load_config(config, list(routed.pipeline))
        load_rig(RIGS[rig], routed.rig)
        rarm.load_config(None, [f"backend={json.dumps(backend)}", *routed.robot])
    except ValueError as err:
        raise ValueError(f"--set: {err}") from None
    return TrialsConfig(backend=backend, rig=rig, numerics=numerics, time_limit_s=time_limit_s,
                        pipeline_config=config, overrides=routed)


def robot_env_builder(base) -> Callable[[Sequence[str]], Any]:
    """`build_env(overrides)` for `robot_chunk_runner`: the Env of `base` (a TrialsConfig) with a point's
    overrides routed like `--set` and applied after the fixed ones."""
    from neurojax.experiments.trials import Overrides, build_env

    def build(overrides):
        return build_env(dataclasses.replace(base, overrides=base.overrides + Overrides.route(overrides)))[0]

    return build


def check_robot_points(base, points: Sequence[dict], keys: Sequence[str]) -> None:
    """Load each point's pipeline config (the fixed overrides of `base`, then the point's), so that a bad
    key or value raises a ValueError naming the point before any Env is built."""
    from neurojax.experiments.trials import Overrides
    from neurojax.paper import load_config
    for p in points:
        try:
            routed = base.overrides + Overrides.route(point_overrides(p, keys))
            load_config(base.pipeline_config, list(routed.pipeline))
        except ValueError as err:
            raise ValueError(f"scan point {p['point']}: {err}") from None


def robot_chunk_runner(keys: Sequence[str], build_env: Callable[[list[str]], Any], seeds: Sequence[int],
                       targets: Sequence[str], energy: bool = False, timing: Timing | None = None,
                       pad_to: int = 0) -> Callable:
    """run_chunk for robot scans: each point's Env (`build_env(overrides)`) runs every trial
    (seeds x targets); on MJX the chunk's points of one structure run as one vmapped program
    (`neurojax.experiments.closed_loop.run_envs`), padded to `pad_to` points by repeating the last Env
    (its rows dropped) so that chunks of any size share one program shape; the row holds
    `experiments.trials.summarize`'s success rates under the three rules, classification accuracy,
    offsets and time (values; 95 % intervals as lists), and `by_target`: target -> rule -> success
    rate (and -> classification_accuracy)."""
    from neurojax.experiments.trials import summarize
    from neurojax.experiments import closed_loop as rtrial

    tr_seeds = [s for s in seeds for _ in targets]
    tr_targets = [g for _ in seeds for g in targets]

    def run_chunk(items):
        envs = [build_env(point_overrides(it, keys)) for it in items]
        pad = max(0, pad_to - len(envs)) if envs and envs[0].arm.spec.backend == "mjx" else 0
        t0 = time.monotonic()
        logs = rtrial.run_envs(envs + envs[-1:] * pad, tr_seeds, tr_targets)[:len(envs)]
        if timing is not None:
            timing.run_s += time.monotonic() - t0
            timing.point_trials += len(tr_seeds) * len(envs)
        rows = []
        for env, log in zip(envs, logs):
            em = rtrial.make_energy_model(env.pipe.net) if energy else None
            recs = [{"seed": sd, "target": g, **rtrial.record(env, log, i, g, em)}
                    for i, (sd, g) in enumerate(zip(tr_seeds, tr_targets))]
            s = summarize(recs)
            row = {"trials": len(recs)}
            for k in ROBOT_METRICS + ("contact_rate", "energy_mj"):
                row[k] = s[k]["value"]
                row[f"{k}_ci95"] = list(s[k]["ci95"])
            row["by_target"] = {g: {k: c["value"] for k, c in cells.items()} for g, cells in s["by_target"].items()}
            row["visited"] = [r["visited"] for r in recs]
            rows.append(row)
        return rows

    return run_chunk


# ------------------------------------------------------------------------------------ plots
def plot_scan(table: list[dict], keys: Sequence[str], metrics: Sequence[str], out: Path,
              random: bool = False, config: str | None = None) -> list[Path]:
    """Heatmaps (2-key grid), lines (1 key) or scatter plots (random / more keys) of each metric, titled
    with the number of points and the config they vary."""
    from neurojax.experiments import record_plots as plots_sweep
    out = Path(out)
    paths = []
    for m in metrics:
        if not any(isinstance(r.get(m), (int, float)) and r.get(m) == r.get(m) for r in table):
            continue
        if len(keys) == 2 and not random:
            paths.append(plots_sweep.heatmap(table, keys[0], keys[1], m, out / f"scan_{m}.png", config=config))
        elif len(keys) == 1:
            paths.append(plots_sweep.lines(table, keys[0], m, None, out / f"scan_{m}.png", config=config))
        else:
            paths.append(_scatter(table, keys, m, out / f"scan_{m}.png", config))
    return paths


def _scatter(table, keys, value, path, config: str | None = None) -> Path:
    from matplotlib.figure import Figure
    fig = Figure(figsize=(3.2 * len(keys), 3.0), dpi=100)
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    for ax, k in zip(axes, keys):
        ax.scatter([float(r[k]) for r in table], [float(r[value]) for r in table], s=12)
        ax.set_xlabel(k, fontsize=8)
        ax.set_ylabel(value, fontsize=8)
    fig.suptitle(f"{value}, n = {len(table)} points" + (f" ({config})" if config else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def format_table(table: list[dict], keys: Sequence[str], metrics: Sequence[str]) -> str:
    """The scan's table as aligned text (one row per point)."""
    cols = ["point", *keys, *metrics]

    def cell(v):
        if isinstance(v, float):
            return "-" if v != v else f"{v:.3g}"
        return str(v)

    rows = [[cell(r.get(c)) for c in cols] for r in table]
    w = [max(len(c), *(len(r[i]) for r in rows)) if rows else len(c) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w[i]) for i, c in enumerate(cols))]
    lines += ["  ".join(v.rjust(w[i]) for i, v in enumerate(r)) for r in rows]
    return "\n".join(lines)
