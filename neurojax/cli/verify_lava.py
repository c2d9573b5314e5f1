"""`neurojax verify-lava PATH...`: rebuild each Lava trace's network from its metadata and compare."""
from __future__ import annotations

from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("paths", nargs="+", metavar="PATH", help="trace .npz files or folders of them")


def _files(paths: list[str]) -> list[Path]:
    files = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found = sorted(path.glob("*.npz"))
            if not found:
                raise FileNotFoundError(f"{path}: folder holds no .npz trace files")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise FileNotFoundError(f"{path}: no such file or folder")
    return files


def main(args) -> int:
    from neurojax.engine.lava_traces import verify

    passed = failed = 0
    for f in _files(args.paths):
        check = verify(f)
        passed += check.ok
        failed += not check.ok
        print(f"{'PASS' if check.ok else 'FAIL'} {f}: {check.message}", flush=True)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0
