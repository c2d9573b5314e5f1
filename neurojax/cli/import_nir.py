"""`neurojax import-nir FILE.nir --check-against classifier`: run an imported NIR graph beside the shipped network."""
from __future__ import annotations

import dataclasses
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("path", metavar="FILE.nir", help="the NIR graph to import")
    p.add_argument("--check-against", choices=("classifier",), default="classifier",
                   help="the shipped network to compare with, step by step")
    p.add_argument("--numerics", choices=("fixed", "float"), default="fixed",
                   help="fixed: Loihi 2 bit-exact; float: Lava floating_pt, both sides")
    p.add_argument("--steps", type=int, default=40, help="steps to run")
    p.add_argument("--seed", type=int, default=0, help="seed of the random input spikes")


def main(args) -> int:
    from neurojax.bridges import compare, networks, nir_graph
    from neurojax.engine.network import build

    if not Path(args.path).is_file():
        raise FileNotFoundError(f"{args.path}: no such file")
    if args.steps < 1:
        raise ValueError(f"--steps {args.steps} must be >= 1")
    reference = networks.load(args.check_against).net
    if args.numerics == "float":
        reference = build(dataclasses.replace(reference.spec, numerics="float"))
    ours = build(nir_graph.from_nir(args.path, args.numerics))
    diff = compare.first_difference(ours, reference, compare.random_input(reference, args.steps, args.seed))
    if diff is None:
        print(f"bit-identical: {len(reference.spec.populations)} populations (s, u, v), {args.steps} steps, "
              f"seed {args.seed}")
        return 0
    print(diff)
    return 1
