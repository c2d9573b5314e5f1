"""Seed discipline: development seeds choose parameters, evaluation seeds only score them.

Development seeds are `0 <= seed < EVALUATION_START`: every scan, tuning run, CPU check and
classifier training or validation set uses only these. Evaluation seeds are `>= EVALUATION_START`;
the paper-comparison set is `neurojax trials --n 250 --target random --seed 1000000`. Keeping the two
apart means a figure compared with the paper was never looked at while choosing a parameter.
"""
from __future__ import annotations

from collections.abc import Iterable

EVALUATION_START = 1_000_000
DEVELOPMENT = f"development seeds 0 <= seed < {EVALUATION_START:,}"
EVALUATION = f"evaluation seeds >= {EVALUATION_START:,}"


def is_development(seed: int) -> bool:
    """True for a development seed (0 <= seed < EVALUATION_START)."""
    return 0 <= int(seed) < EVALUATION_START


def is_evaluation(seed: int) -> bool:
    """True for an evaluation seed (seed >= EVALUATION_START)."""
    return int(seed) >= EVALUATION_START


def check_development_seeds(seeds: Iterable[int], what: str) -> None:
    """Raise ValueError (one line naming both ranges) unless every seed is a development seed.

    `what` names the caller and its option, e.g. "neurojax scan --seed/--trials".
    """
    bad = [int(s) for s in seeds if not is_development(s)]
    if bad:
        kind = "an evaluation seed" if is_evaluation(bad[0]) else "not a seed of either range"
        raise ValueError(f"{what}: seed {bad[0]:,} is {kind} ({len(bad)} of the seeds are outside the "
                         f"development range); scans and tuning use {DEVELOPMENT}, {EVALUATION} only score")


def seed_set(seeds: Iterable[int]) -> str:
    """Which range a run's seeds are from: "development", "evaluation", "mixed" or "none"."""
    kinds = {"evaluation" if is_evaluation(s) else "development" if is_development(s) else "invalid"
             for s in seeds}
    if not kinds:
        return "none"
    return kinds.pop() if len(kinds) == 1 else "mixed"
