"""The only functions a program can call: pure numeric helpers, no Python objects, files or imports."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

MAX_RANGE = 10_000  # a program cannot make a vector longer than this


def _wrap(a):
    return -((180.0 - np.asarray(a, dtype=float)) % 360.0) + 180.0


def _range(*args):
    if not 1 <= len(args) <= 3:
        raise ValueError("range takes 1 to 3 numbers")
    start, stop, step = (0.0, args[0], 1.0) if len(args) == 1 else (args[0], args[1], args[2] if len(args) == 3
                                                                      else 1.0)
    if step == 0:
        raise ValueError("range step must not be 0")
    n = np.ceil((stop - start) / step)
    if not np.isfinite(n) or n > MAX_RANGE:
        raise ValueError(f"range would have more than {MAX_RANGE} elements")
    return start + step * np.arange(max(0, int(n)), dtype=float)


def _link_rank(state):
    # outage (0) has no usable path at all, so it ranks after second-order NLOS
    s = np.asarray(state, dtype=float)
    return np.where(s == 0, 4.0, s)


def _scalar(f: Callable) -> Callable:
    return lambda *a: f(*(np.asarray(v, dtype=float) for v in a))


BUILTINS: dict[str, Callable] = {
    "abs": _scalar(np.abs),
    "sqrt": _scalar(np.sqrt),
    "cos": _scalar(np.cos), "sin": _scalar(np.sin), "tan": _scalar(np.tan),
    "atan2": _scalar(np.arctan2),
    "cosd": _scalar(lambda a: np.cos(np.radians(a))),
    "sind": _scalar(lambda a: np.sin(np.radians(a))),
    "atan2d": _scalar(lambda y, x: np.degrees(np.arctan2(y, x))),
    "deg": _scalar(np.degrees), "rad": _scalar(np.radians),
    "wrap": _scalar(_wrap),
    "min": lambda *a: np.min(np.concatenate([np.ravel(v) for v in a])),
    "max": lambda *a: np.max(np.concatenate([np.ravel(v) for v in a])),
    "sum": lambda v: np.sum(v),
    "len": lambda v: float(np.size(v)),
    "norm": lambda v: float(np.linalg.norm(np.asarray(v, dtype=float))),
    "range": _range,
    "link_rank": _link_rank,
}

BUILTIN_HELP = {
    "abs": "absolute value", "sqrt": "square root", "cos": "cosine (radians)", "sin": "sine (radians)",
    "tan": "tangent (radians)", "atan2": "atan2(y, x) in radians", "cosd": "cosine of degrees",
    "sind": "sine of degrees", "atan2d": "atan2(y, x) in degrees", "deg": "radians to degrees",
    "rad": "degrees to radians", "wrap": "wrap degrees to (-180, 180]", "min": "smallest element",
    "max": "largest element", "sum": "sum of elements", "len": "number of elements",
    "norm": "Euclidean length", "range": "range(start, stop, step): a vector, as Python's",
    "link_rank": "link state ordered by severity: LOS 1, 1-NLOS 2, 2+-NLOS 3, outage 4",
}
