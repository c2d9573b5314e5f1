"""`neurojax export-lava {classifier,pipeline} --out DIR`: lava-dl netx HDF5 and a runnable Lava process script."""
from __future__ import annotations


def add_arguments(p) -> None:
    p.add_argument("network", choices=("classifier", "pipeline"),
                   help="classifier: DIR/classifier.net (netx); pipeline: also DIR/pipeline_lava.py and its weights")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write into")
    p.add_argument("--config", help="pipeline config TOML (default configs/paper.toml)")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override pipeline config values")
    p.add_argument("--overwrite", action="store_true", help="replace files of an earlier export in --out")


def main(args) -> int:
    from neurojax.bridges import lava_export
    from neurojax.cli.paths import check_dir

    names = lava_export.OUTPUTS[args.network]
    check_dir(args.out, names, args.overwrite)
    for path in lava_export.export(args.network, args.out, args.config, tuple(args.set)):
        print(f"wrote {path}")
    return 0
