"""`neurojax export-nir {classifier,pipeline} --out FILE.nir`: the network as a NIR graph with Loihi metadata."""
from __future__ import annotations


def add_arguments(p) -> None:
    p.add_argument("network", choices=("classifier", "pipeline"), help="what to export")
    p.add_argument("--out", required=True, metavar="FILE.nir", help="the NIR (HDF5) file to write")
    p.add_argument("--config", help="pipeline config TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override pipeline config values")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")


def main(args) -> int:
    from neurojax.bridges import networks, nir_graph
    from neurojax.cli.paths import check_file

    nir = nir_graph.load_nir()
    out = check_file(args.out, args.overwrite)
    exp = networks.load(args.network, args.config, tuple(args.set))
    graph = nir_graph.to_nir(exp.net, exp.outputs, input_shapes=exp.input_shapes, description=exp.description,
                             type_check=args.network == "classifier")
    out.parent.mkdir(parents=True, exist_ok=True)
    nir.write(out, graph)
    missing = graph.metadata["neurojax"]["not_expressible"]
    print(f"wrote {out}: {len(graph.nodes)} nodes, {len(graph.edges)} edges; "
          f"{len(missing)} entries NIR cannot express (metadata neurojax.not_expressible)")
    return 0
