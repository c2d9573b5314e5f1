"""Which sockets the memory DNF holds at the first CoD spike: the count behind docs/pipeline.md,
"Memory commit". With the memory latching on the gate alone (`--set memory.from_cod=0
memory.from_selective=8`) the search's first, competing peaks fill it with sockets never classified.

    python benchmarks/memory_at_cod.py --n 32 --seed 300000 [--set KEY=VALUE ...]

CPU rig, native backend, 30 s per trial; development seeds only. Per trial: target, success, the
first CoD step (300 if none by then), the sockets (SOCKETS order) with memory spikes up to it.
"""
import argparse

import numpy as np

from neurojax.experiments import closed_loop as cl
from neurojax.experiments import seeds as seedrules
from neurojax.experiments.trials import Overrides, TrialsConfig, build_env, make_items


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=32)
    p.add_argument("--seed", type=int, default=300000)
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE")
    a = p.parse_args()
    seedrules.check_development_seeds(range(a.seed, a.seed + a.n), "benchmarks/memory_at_cod.py")
    env, _ = build_env(TrialsConfig(backend="native", rig="cpu", time_limit_s=30.0, overrides=Overrides.route(a.set)))
    classes, labels = env.pipe.classes, np.asarray(env.labels)
    items = make_items(a.n, "random", a.seed, classes)
    several = failed = failed_several = 0
    for k in range(0, a.n, 8):
        chunk = items[k:k + 8]
        log = cl.run_batch(env, [it["seed"] for it in chunk], [it["target"] for it in chunk])
        for j, it in enumerate(chunk):
            rec = cl.record(env, log, j, it["target"])
            spikes = cl.unpack(env, log.packed[j, :rec["steps"]])
            cod = np.flatnonzero(spikes["eb1_cod"].reshape(-1))
            first = int(cod[0]) if len(cod) else min(rec["steps"], 300)
            mem = spikes["memory"][:first + 1].reshape(first + 1, *labels.shape).any(0)
            held = [int(s) for s in range(len(classes)) if mem[labels == s].any()]
            several += len(held) > 1
            failed += not rec["success"]
            failed_several += (not rec["success"]) and len(held) > 1
            print(f"seed {it['seed']} {it['target']:<11} success {rec['success']!s:<5} first CoD {first:>4} memory {held}")
    print(f"{a.n} trials: memory holds more than one socket at the first CoD in {several}; "
          f"{failed} failures, {failed_several} of them of that kind")


if __name__ == "__main__":
    main()
