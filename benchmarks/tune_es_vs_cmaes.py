"""neurojax tune's evolution strategy (`neurojax.sweeps.tune.tune`) against cmaes' CMA-ES with margin
(CMAwM, made for integer keys) and random search, at the budgets `neurojax tune` runs with, on
synthetic objectives shaped like its space. Needs `pip install cmaes` (not a neurojax dependency).

Space: the six integer keys of docs/tuning.md's command with their ranges. Objectives (larger better):
`bowl`, minus the squared distance (in range units) to a random optimum; `rugged`, the bowl plus a
cosine ripple of 5 periods per range (many local optima). Each optimiser gets G generations of P
points (the objective counts distinct points only: repeats are memoised, as in neurojax tune);
reported: the mean and 10th percentile of the best score over 40 seeds.

    python benchmarks/tune_es_vs_cmaes.py --generations 6 20 --popsize 8
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from neurojax.sweeps import tune as nt

SPACE = nt.parse_space(["inhibitor.to_selective=-60:-5", "memory.to_selective=-30:-1",
                        "nsm.cod_to_selective=-255:-60", "classifier.readout.from_classifier=1:8",
                        "classifier.readout.neuron.vth=4:30", "selective.input_weight=4:16"])
LO = np.array([p.lo for p in SPACE], float)
HI = np.array([p.hi for p in SPACE], float)


def objective(kind: str, rng: np.random.Generator):
    opt = rng.uniform(0.1, 0.9, len(SPACE))

    def f(x: np.ndarray) -> float:
        u = (x - LO) / (HI - LO)
        bowl = -float(((u - opt) ** 2).sum())
        return bowl if kind == "bowl" else bowl + 0.05 * float(np.cos(2 * np.pi * 5 * (u - opt)).sum())
    return f


def run_ours(f, G, P, seed, init):
    res = nt.tune(lambda pts: [f(np.array([p[s.key] for s in SPACE], float)) for p in pts], SPACE, G, P, seed,
                  init=dict(zip([s.key for s in SPACE], init)), sigma0=0.12)
    return res.best_score


def run_cmawm(f, G, P, seed, init):
    """cmaes.CMAwM in the unit cube (integer steps by the margin), the start as generation 0's first point."""
    from cmaes import CMAwM
    u0 = (init - LO) / (HI - LO)
    opt = CMAwM(mean=u0, sigma=0.12, bounds=np.tile([0.0, 1.0], (len(SPACE), 1)),
                steps=1.0 / (HI - LO), seed=seed, population_size=P)
    memo, best = {}, -np.inf
    for g in range(G):
        sols = []
        for i in range(P):
            x_eval, x_tell = opt.ask()
            if g == 0 and i == 0:
                x_eval, x_tell = u0, u0
            x = np.round(LO + x_eval * (HI - LO))
            key = tuple(x)
            if key not in memo:
                memo[key] = f(x)
            best = max(best, memo[key])
            sols.append((x_tell, -memo[key]))
        opt.tell(sols)
    return best


def run_random(f, G, P, seed, init):
    rng = np.random.default_rng(seed)
    xs = np.round(rng.uniform(LO, HI, (G * P - 1, len(SPACE))))
    return max([f(init)] + [f(x) for x in xs])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--generations", type=int, nargs="+", default=[6, 20])
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--seeds", type=int, default=40)
    a = ap.parse_args()
    init = np.round((LO + HI) / 2)
    for kind in ("bowl", "rugged"):
        for G in a.generations:
            for name, fn in (("neurojax tune ES", run_ours), ("cmaes CMAwM", run_cmawm), ("random", run_random)):
                best = np.array([fn(objective(kind, np.random.default_rng([7, s])), G, a.popsize, s, init)
                                 for s in range(a.seeds)])
                print(json.dumps({"objective": kind, "generations": G, "popsize": a.popsize, "optimiser": name,
                                  "mean_best": round(float(best.mean()), 4),
                                  "p10_best": round(float(np.quantile(best, 0.1)), 4)}))


if __name__ == "__main__":
    main()
