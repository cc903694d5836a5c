"""The evaluation protocol's settings: repeats and seeds, light to import, so the command line can show them."""

from __future__ import annotations

from dataclasses import dataclass

from piprl.checks import SEED_RANGE, whole
from piprl.errors import BadValue


def check_seeds(seed: int, repeats: int) -> None:
    """An evaluation's seeds, ``seed … seed + repeats - 1``, must each be a seed piprl takes (docs/limits.md)."""
    if not (SEED_RANGE.holds(seed) and whole(1, 10_000).holds(repeats) and SEED_RANGE.holds(seed + repeats - 1)):
        raise BadValue(f"seeds {seed} to {seed + repeats - 1}: every seed must be a whole number from 0 to "
                       f"{SEED_RANGE.high:,} and repeats from 1 to 10,000")


@dataclass(frozen=True)
class EvaluateConfig:
    """The evaluation protocol's settings (the ``evaluate`` section of a settings file).

    Attributes:
        repeats: episodes per target, seeds ``seed`` … ``seed + repeats - 1`` (the paper: 20).
        seed: the first episode seed.
    """

    repeats: int = 20
    seed: int = 0

    def __post_init__(self):
        check_seeds(self.seed, self.repeats)
