"""In-loop confusion of the classifier's read-out: each answer made during the search (before the EB2
onset) against the socket under the peak at that step, and how many wrong answers repeat the class
answered at the previous socket (the stale answers of docs/classifier.md, "Why no current memory").

    python benchmarks/inloop_confusion.py --n 32 --seed 500000 [--set KEY=VALUE ...]

CPU rig, native backend, 30 s per trial; development seeds only.
"""
import argparse

import numpy as np

from neurojax.experiments import closed_loop as cl
from neurojax.experiments import seeds as seedrules
from neurojax.experiments.trials import Overrides, TrialsConfig, build_env, make_items
from neurojax.paper.timeline import peak_sockets, seen_sockets, socket_counts, timeline


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=32)
    p.add_argument("--seed", type=int, default=500000)
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE")
    a = p.parse_args()
    seedrules.check_development_seeds(range(a.seed, a.seed + a.n), "benchmarks/inloop_confusion.py")
    env, _ = build_env(TrialsConfig(backend="native", rig="cpu", time_limit_s=30.0, overrides=Overrides.route(a.set)))
    classes, pm = env.pipe.classes, env.pipe.cfg.run.peak_min
    items = make_items(a.n, "random", a.seed, classes)
    conf = np.zeros((len(classes) + 1, len(classes)), int)   # last row: no socket seen (scored wrong)
    wrong = stale = 0
    for k in range(0, a.n, 8):
        chunk = items[k:k + 8]
        log = cl.run_batch(env, [it["seed"] for it in chunk], [it["target"] for it in chunk])
        for j in range(len(chunk)):
            m = int(log.active[j].sum())
            spikes = cl.unpack(env, log.packed[j, :m])
            counts = socket_counts(spikes["selective"], env.labels, len(classes))
            tl = timeline(spikes, classes, None, env.pipe.classifier_out, pm, counts=counts)
            seen = seen_sockets(peak_sockets(counts, pm), tl["visited"], tl["visit_steps"], classes)
            end = tl["eb2_onset_step"] or m + 1
            prev = None
            for e in tl["classifications"]:
                if e["step"] >= end:
                    continue
                s, ans = int(seen[e["step"] - 1]), classes.index(e["class"])
                conf[s if s >= 0 else len(classes), ans] += 1
                if s != ans:
                    wrong += 1
                    stale += int(prev is not None and prev[0] != s and prev[1] == ans)
                prev = (s, ans)
    print("rows: socket under the peak (last: none), columns: answer (" + ", ".join(classes) + ")")
    print(conf)
    print(f"answers {conf.sum()}, wrong {wrong}, wrong answers repeating the previous socket's answer {stale}")


if __name__ == "__main__":
    main()
