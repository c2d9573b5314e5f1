"""Checks of a command's output paths, run before any work: a bad `--out` fails at once, not after the run."""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path


def _existing_ancestor(path: Path) -> Path:
    """The nearest of `path` and its parents that exists (the folder a mkdir would write in)."""
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_creatable(path: Path, flag: str) -> None:
    """Raise ValueError unless `path`, or the folders leading to it, can be created or written."""
    base = _existing_ancestor(path)
    if not base.is_dir():
        raise ValueError(f"{flag} {path}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: {base} is not writable")


def check_dir(path: str | Path, writes: Iterable[str] = (), overwrite: bool = False, flag: str = "--out") -> Path:
    """`path` as an output folder: not a file, writable, and holding none of the files `writes`
    unless `overwrite`. Nothing is created; returns `path` as a Path."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {path} is a file; give a folder")
    _check_creatable(path, flag)
    clash = [name for name in writes if (path / name).exists()]
    if clash and not overwrite:
        raise ValueError(f"{flag} {path} already holds {', '.join(clash)}; pass --overwrite to replace "
                         f"them or choose another {flag}")
    return path


def check_file(path: str | Path, overwrite: bool = False, flag: str = "--out") -> Path:
    """`path` as an output file: not a folder, in a writable folder, and new unless `overwrite`."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} {path} is a folder; give a file name")
    if path.exists() and not overwrite:
        raise ValueError(f"{flag} {path} already exists; pass --overwrite to replace it or choose another {flag}")
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{flag} {path} is not writable")
    if not path.exists():
        _check_creatable(path.parent, flag)
    return path
