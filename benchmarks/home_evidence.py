"""How much classifier evidence a home-pose run's peak gives the read-out, per socket.

For each seed, one home-pose run (the `neurojax reproduce` events) with the user asking for
`--target`; over the steps where the selective peak sits on each socket (the timeline's rule,
`timeline.peak_sockets`), it counts the gated field's spikes
per step and the classifier's output spikes per step for each class. It also prints the read-out's
equilibrium for the steadiest class (rate x weight / decay, against its threshold) and the input
events per step in each socket's quadrant.

    python benchmarks/home_evidence.py --seed 400000 --seeds 10 --target ethernet --steps 400
"""
from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from neurojax.experiments.home_pose import load_rig, make_home_events, socket_labels
from neurojax.experiments.seeds import check_development_seeds
from neurojax.paper import build_pipeline, load_config
from neurojax.paper.timeline import peak_sockets, socket_counts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=400000)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--target", default="ethernet")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    check_development_seeds(range(a.seed, a.seed + a.seeds), "home_evidence.py --seed/--seeds")
    cfg = load_config(None, a.set)
    rig = load_rig(cfg.run.scene)
    pipe = build_pipeline(cfg, "fixed", probes=("selective.s", "gated.s", "cls_out.s"))
    net, classes = pipe.net, pipe.classes
    labels = socket_labels(rig, cfg.input.shape)
    events_of = make_home_events(rig)
    user = jnp.asarray(pipe.user_input(a.target))

    @jax.jit
    def run(key):
        def body(s, e):
            return net.step(net.params, s, {"events": e, "user": user, "contact": jnp.zeros((1,), bool)})
        events = events_of(key, a.steps)
        return jax.lax.scan(body, net.state, events)[1], events

    ro = cfg.classifier.readout
    decay = ro.neuron.dv / 4096
    print(f"target {a.target}, {a.steps} steps; read-out: weight {ro.from_classifier}, dv {ro.neuron.dv} "
          f"(decay {decay:.3f} per step), vth {ro.neuron.vth}")
    print("seed     socket       steps  gated/step  classifier output spikes per step (" + ", ".join(classes)
          + ")  equilibrium of the top class")
    quadrant = []
    for seed in range(a.seed, a.seed + a.seeds):
        out, events = run(jax.random.PRNGKey(seed))
        out = {k: np.asarray(v) for k, v in out.items()}
        quadrant.append(socket_counts(np.asarray(events), labels, len(classes)).mean(0))
        where = peak_sockets(socket_counts(out["selective.s"], labels, len(classes)), cfg.run.peak_min)
        gated = out["gated.s"].reshape(a.steps, -1).sum(1)
        cls = out["cls_out.s"].reshape(a.steps, -1)
        for k, name in enumerate(classes):
            on = where == k
            if on.sum() < 5:
                continue
            rate = cls[on].mean(0)
            eq = rate.max() * ro.from_classifier / decay
            print(f"{seed:<8d} {name:<12s} {int(on.sum()):5d}  {gated[on].mean():10.1f}  "
                  + "  ".join(f"{r:.2f}" for r in rate) + f"   {eq:5.1f} ({classes[int(rate.argmax())]})")
    q = np.asarray(quadrant)
    print("input events per step in each socket's quadrant, mean [min-max] over the seeds: "
          + ", ".join(f"{n} {q[:, k].mean():.1f} [{q[:, k].min():.1f}-{q[:, k].max():.1f}]" for k, n in enumerate(classes)))


if __name__ == "__main__":
    main()
