"""Range checks for configuration dataclasses: a wrong value fails where it is made, naming class and field."""

from __future__ import annotations

import math


def check_ranges(obj, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()) -> None:
    """Raise ``ValueError("Class.field: …")`` unless every ``positive`` field is a finite number above 0 and
    every ``nonnegative`` field a finite number of 0 or more."""
    for names, ok, want in ((positive, lambda v: v > 0, "above 0"), (nonnegative, lambda v: v >= 0, "of 0 or more")):
        for name in names:
            v = getattr(obj, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not ok(v):
                raise ValueError(f"{type(obj).__name__}.{name}: must be a finite number {want}, got {v!r}")
