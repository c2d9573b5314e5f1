"""The paper's reported figures (configs/paper_results.toml), the column every comparison table prints beside ours."""
from __future__ import annotations

from functools import lru_cache

from neurojax.engine import config as nconfig


@lru_cache(maxsize=1)
def _table() -> dict:
    return nconfig.read_table(nconfig.config_dir() / "paper_results.toml")


def trials() -> dict:
    """Closed-loop figures: servo success, classification, offset, time to contact (numbers)."""
    return {k: v for k, v in _table()["trials"].items() if k != "text"}


def trials_text() -> dict:
    """The same figures as the tables print them ("68% (250 trials)", ...)."""
    return dict(_table()["trials"]["text"])


def insertion() -> dict:
    """The insertion figures of the real robot (text)."""
    return dict(_table()["insertion"])


def timeline() -> dict:
    """The on-chip home-pose timeline, event -> the paper's step (text)."""
    return dict(_table()["timeline"])
