"""Provenance of a result folder: the code, configs, weights, versions, device and command behind it.

`collect(...)` returns the dict stored under `provenance` in meta.json and summary.json of every
`run`, `reproduce`, `trials`, `scan` and `tune` output, so a table can name what produced it.
`check_resume(old, new, ...)` refuses to continue a sweep whose commit, configs or weights changed
(records of two codes in one file), unless the caller allows it.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

UNKNOWN = "unknown"
PACKAGES = {"jax": "jax", "jaxlib": "jaxlib", "mujoco": "mujoco", "mujoco_mjx": "mujoco-mjx",
            "numpy": "numpy", "flax": "flax"}
RESUME_FIELDS = ("git_commit", "source_sha256", "config_sha256", "classifier_weights_sha256")
SOURCE_PACKAGES = ("neurojax", "robot")
ALLOW_FLAG = "--allow-provenance-change"


class ProvenanceError(ValueError):
    """A resume would mix records made by another commit, config or classifier."""


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex); FileNotFoundError naming the file if it is missing."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"provenance: {path} does not exist")
    return hashlib.sha256(path.read_bytes()).hexdigest()


def source_root() -> Path:
    """The folder holding the imported `neurojax` package (a checkout's root, or site-packages)."""
    import neurojax
    return Path(neurojax.__file__).resolve().parents[1]


def source_sha256(root: Path | None = None) -> str:
    """SHA-256 over the path and bytes of every .py file of the `neurojax` and `robot` packages under
    `root`: names the code of a run where git cannot (an install, or a copied tree on a stale checkout)."""
    root = Path(root or source_root()).resolve()
    h = hashlib.sha256()
    for pkg in SOURCE_PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_state(root: Path | None = None) -> tuple[str, bool | str]:
    """(commit, dirty) of the checkout whose root is `root`; ("unknown", "unknown") outside one.

    A folder inside some other repository (an install in a venv under a checkout) is not a checkout
    of neurojax: its toplevel must be `root` itself. `dirty` ignores untracked files.
    """
    root = Path(root or source_root()).resolve()
    top = _git(root, "rev-parse", "--show-toplevel")
    if not top or Path(top).resolve() != root:
        return UNKNOWN, UNKNOWN
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    if commit is None:
        return UNKNOWN, UNKNOWN
    return commit, (UNKNOWN if status is None else bool(status))


def versions() -> dict[str, str | None]:
    """Python and the numerics packages' installed versions (None where not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for key, dist in PACKAGES.items():
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = None
    return out


def device() -> dict[str, Any]:
    """The default JAX device's platform and kind, how many devices there are, and `XLA_FLAGS` (which
    decide, e.g., whether GPU results repeat bit for bit: `neurojax.cli.determinism`)."""
    import jax
    devs = jax.devices()
    return {"platform": devs[0].platform, "device_kind": devs[0].device_kind, "count": len(devs),
            "xla_flags": os.environ.get("XLA_FLAGS", "")}


def config_label(path: Path) -> str:
    """A config file's name in provenance: `configs/NAME` for a shipped config, else its path."""
    from neurojax.engine import config as nconfig
    path = Path(path)
    try:
        if path.resolve().parent == nconfig.config_dir().resolve():
            return f"configs/{path.name}"
    except FileNotFoundError:
        pass
    return str(path)


def resolve_config(path: str | Path | None, default_name: str) -> Path:
    """The config file a loader reads: `path`, or the shipped `configs/<default_name>`."""
    from neurojax.engine import config as nconfig
    return Path(path) if path else nconfig.config_dir() / default_name


def config_chain(path: str | Path) -> list[Path]:
    """`path` and every file it `extends` (resolved as `engine.config.read_table` does: beside the file,
    else a shipped config), so a change in a base config shows in the provenance too."""
    import tomllib

    from neurojax.engine import config as nconfig
    chain, path = [], Path(path)
    while path.is_file() and path.resolve() not in {p.resolve() for p in chain}:
        chain.append(path)
        base = tomllib.loads(path.read_text()).get("extends")
        if not isinstance(base, str):
            break
        path = path.parent / base if (path.parent / base).is_file() else nconfig.config_dir() / base
    return chain or [path]


def weights_path(weights: str | Path | None) -> Path:
    """The classifier weights a pipeline loads: `weights`, or the shipped classifier.npz when empty."""
    from neurojax.paper.classifier.deploy import DEFAULT_PATH
    return Path(weights) if weights else Path(DEFAULT_PATH)


def command(argv: Sequence[str]) -> list[str]:
    """The command line as a user would type it: `neurojax ARGS` for the entry script or `python -m neurojax`."""
    argv = list(argv)
    if argv and Path(argv[0]).name in ("neurojax", "__main__.py"):
        return ["neurojax", *argv[1:]]
    return argv


def collect(configs: Mapping[str, str | Path | None], weights: str | Path | None, overrides: Sequence[str],
            argv: Sequence[str] | None = None, root: Path | None = None) -> dict:
    """The provenance dict of a run.

    Args: configs: default file name -> the path given on the command line or None (the shipped
      one), e.g. {"paper.toml": args.config, "scene.toml": None}; weights: the pipeline config's
      `classifier.weights` ("" or None: the shipped weights); overrides: every `--set`;
      argv: the command (default sys.argv); root: the source checkout (default: neurojax's).
    Returns: {git_commit, dirty, source_sha256, neurojax_version, config_sha256 {label: sha} (each file and
      the files it extends), classifier_weights_sha256, overrides, versions, device, command}.
    """
    import neurojax
    commit, dirty = git_state(root)
    files = [f for name, p in configs.items() for f in config_chain(resolve_config(p, name))]
    return {"git_commit": commit, "dirty": dirty, "source_sha256": source_sha256(root),
            "neurojax_version": neurojax.__version__,
            "config_sha256": {config_label(p): sha256_file(p) for p in files},
            "classifier_weights_sha256": sha256_file(weights_path(weights)),
            "overrides": list(overrides), "versions": versions(), "device": device(),
            "command": command(sys.argv if argv is None else argv)}


def home_run(cfg, config: str | Path | None, sets: Sequence[str]) -> dict:
    """`collect` of a home-pose run (`neurojax run`, `neurojax reproduce`) of pipeline config `cfg`:
    the pipeline TOML, the scene it names (`run.scene`, as `home_pose.load_rig` finds it), its weights."""
    scene = Path(cfg.run.scene)
    return collect({"paper.toml": config, cfg.run.scene: scene if scene.is_file() else None},
                   cfg.classifier.weights, sets)


def differences(old: Mapping | None, new: Mapping) -> list[tuple[str, Any, Any]]:
    """(field, recorded, now) for each of RESUME_FIELDS that differs; a missing record differs in all."""
    old = old or {}
    missing = "<not recorded>"
    same = lambda k: json.dumps(old.get(k, missing), sort_keys=True) == json.dumps(new.get(k), sort_keys=True)  # noqa: E731
    return [(k, old.get(k, missing), new.get(k)) for k in RESUME_FIELDS if not same(k)]


def check_resume(old: Mapping | None, new: Mapping, where: str | Path, allow: bool = False) -> None:
    """Raise ProvenanceError naming the first changed field and both values, unless `allow`."""
    diffs = differences(old, new)
    if diffs and not allow:
        field, a, b = diffs[0]
        more = f" (and {', '.join(d[0] for d in diffs[1:])})" if diffs[1:] else ""
        raise ProvenanceError(f"cannot resume {where}: provenance field {field}{more} differs: recorded {a!r}, "
                              f"now {b!r}; pass {ALLOW_FLAG} to continue anyway")


def write(path: str | Path, provenance: Mapping) -> Path:
    """Add (or replace) the `provenance` key of the JSON object at `path`, creating the file if missing."""
    path = Path(path)
    data = json.loads(path.read_text()) if path.is_file() else {}
    data["provenance"] = dict(provenance)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


def describe(provenance: Mapping | None) -> str:
    """One line: commit (dirty), version, configs and weights (short hashes), device, command."""
    if not provenance:
        return "provenance: not recorded in this folder"
    p = provenance
    commit = p.get("git_commit", UNKNOWN)
    commit = commit[:12] if commit != UNKNOWN else commit
    dirty = {True: " (dirty)", False: "", UNKNOWN: " (dirty: unknown)"}.get(p.get("dirty"), "")
    cfgs = ", ".join(f"{k} {v[:8]}" for k, v in (p.get("config_sha256") or {}).items())
    dev = p.get("device") or {}
    cmd = " ".join(p.get("command") or [])
    src = f", source {p['source_sha256'][:8]}" if p.get("source_sha256") else ""
    return (f"provenance: commit {commit}{dirty}{src}, neurojax {p.get('neurojax_version')}, {cfgs}, "
            f"weights {str(p.get('classifier_weights_sha256'))[:8]}, {dev.get('platform')} "
            f"({dev.get('device_kind')}), jax {(p.get('versions') or {}).get('jax')}; command: {cmd}")
