"""JAX's persistent compilation cache for the `neurojax` command: compiled programs are kept on disk,
so a second run of the same command skips most of its compilation.

The folder is `$JAX_COMPILATION_CACHE_DIR` if set, else `$NEUROJAX_CACHE_DIR`, else
`$XDG_CACHE_HOME/neurojax/jax` (`~/.cache/neurojax/jax`). Every subcommand takes `--no-cache`.
"""
from __future__ import annotations

import os
from pathlib import Path

MIN_COMPILE_S = 0.2  # programs that compile faster than this are not worth a disk entry


def folder() -> Path:
    """Where the cache lives (the environment variables above, in that order)."""
    for var in ("JAX_COMPILATION_CACHE_DIR", "NEUROJAX_CACHE_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "neurojax" / "jax"


def enable(path: Path | None = None) -> Path | None:
    """Turn the cache on in `path` (default `folder()`); returns the folder, or None if it cannot be made."""
    import jax

    path = folder() if path is None else path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path
