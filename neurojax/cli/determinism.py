"""Bitwise-repeatable GPU runs for the `neurojax` command: XLA's deterministic GPU ops are on.

Without them the same 250-trial MJX sweep gives other records on every run (XLA's GPU reductions and
scatters are not bitwise deterministic, and a closed loop amplifies the last bits); with them two runs
give identical records.csv, for about a quarter more run time (docs/reproduction.md "Run to run on the
GPU"). `XLA_FLAGS` that already name the flag win, so `XLA_FLAGS=--xla_gpu_deterministic_ops=false`
turns it off. The CPU backend ignores the flag (its results repeat already).
"""
from __future__ import annotations

import os

FLAG = "--xla_gpu_deterministic_ops"


def enable() -> str:
    """Add `FLAG=true` to `XLA_FLAGS` unless it names the flag already (call before JAX starts a backend)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {FLAG}=true".strip()
    return os.environ["XLA_FLAGS"]
