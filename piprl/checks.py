"""Range checks for configuration dataclasses: a wrong value fails where it is made, naming class, field and range."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from piprl.errors import BadValue


@dataclass(frozen=True)
class Range:
    """The values a numeric setting may take: from ``low`` to ``high``, each end included unless open.

    Ranges keep what a setting drives (an allocation, a loop, a division) within what this machine can do; each
    setting's range and why is listed in ``docs/limits.md``.
    """

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    why: str = ""  # what the range protects, where it is more than "a value that means something"

    def holds(self, v) -> bool:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            return False
        if self.integer and not float(v).is_integer():
            return False
        above = v > self.low if self.low_open else v >= self.low
        below = v < self.high if self.high_open else v <= self.high
        return above and below

    def __str__(self) -> str:
        kind = "a whole number" if self.integer else "a number"
        left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"{kind} in {left}{_num(self.low)}, {_num(self.high)}{right}"


def _num(v: float) -> str:
    if abs(v) >= 1e9:
        return f"{v:.0e}".replace("e+0", "e").replace("e+", "e")
    return f"{v:,.0f}" if float(v).is_integer() and abs(v) >= 10_000 else f"{v:g}"


def positive(high: float, integer: bool = False, why: str = "") -> Range:
    """Above 0, at most ``high``."""
    return Range(0, high, low_open=True, integer=integer, why=why)


def whole(low: int, high: int, why: str = "") -> Range:
    """A whole number from ``low`` to ``high``."""
    return Range(low, high, integer=True, why=why)


SEED_RANGE = whole(0, 2**31 - 1)  # every seed piprl takes; seeds counted up from one (repeats) stay within too
MAX_HORIZON = 100_000  # low-level actions per episode: an episode's records grow with it
MAX_EPISODES = 1_000_000  # training episodes per task
MAX_ENVS = 256  # training episodes side by side: each holds an environment with its own maps in memory


def check_ranges(obj, ranges: Mapping[str, Range] = {}, positive: tuple[str, ...] = (),
                 nonnegative: tuple[str, ...] = ()) -> None:
    """Raise ``ValueError("Class.field: …")`` unless every field of ``ranges`` lies in its range, every
    ``positive`` field is a finite number above 0 and every ``nonnegative`` one a finite number of 0 or more."""
    name = type(obj).__name__
    for field, r in ranges.items():
        v = getattr(obj, field)
        if not r.holds(v):
            raise BadValue(f"{name}.{field}: must be {r}, got {v!r}")
    for fields, ok, want in ((positive, lambda v: v > 0, "above 0"), (nonnegative, lambda v: v >= 0, "of 0 or more")):
        for field in fields:
            v = getattr(obj, field)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not ok(v):
                raise BadValue(f"{name}.{field}: must be a finite number {want}, got {v!r}")
