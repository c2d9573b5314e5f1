"""`neurojax report`: the paper-comparison table of trial folders, recomputed from their records.csv."""
from __future__ import annotations

from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="`neurojax trials --out` folders (records.csv, meta.json); two: also a paired comparison")
    p.add_argument("--markdown", action="store_true", help="print Markdown tables (for docs) instead of plain text")
    p.add_argument("--parquet", action="store_true",
                   help="also write each folder's records as records.parquet (needs neurojax[tables])")


def main(args) -> int:
    from neurojax.sweeps import report

    runs = [report.load_run(folder) for folder in args.runs]   # every folder is read before anything prints
    if args.parquet:
        from neurojax.sweeps import store
        for folder in args.runs:
            print(f"wrote {store.write_parquet(folder)}")
    parts = [report.report_text(run, args.markdown) for run in runs]
    if len(runs) == 2:
        parts.append(report.paired_text(*runs, markdown=args.markdown))
    print("\n\n".join(parts))
    return 0
