"""The language's values: what a program reads from the state, and how its operators treat numbers and vectors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from piprl.programs.builtins import MAX_RANGE
from piprl.programs.program import Declaration

MAX_VECTOR = MAX_RANGE  # elements of any vector a program builds or reads from the state
MAX_ACTIONS = 1_000  # size of the action set Pi
ARITH = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide, "%": np.mod}
_ORDER = {"<": float.__lt__, "<=": float.__le__, ">": float.__gt__, ">=": float.__ge__}
_SCALAR = {float: True, int: True, np.float64: True}  # types compare() takes as plain numbers


def state_value(name: str, value: Any) -> bool | float | np.ndarray:
    """A state value as programs see it: a truth value, a finite number, or a vector of finite numbers.

    Raises:
        ValueError: anything else (text, mappings, complex numbers, NaN or infinity, vectors of more than
            ``MAX_VECTOR`` elements or more than two dimensions), naming the key.
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            number = float(value)
        except OverflowError:
            number = float("inf")
        if not np.isfinite(number):
            raise ValueError(f"state value {name!r} is {value}, not a finite number")
        return number
    if isinstance(value, list | tuple | np.ndarray):
        if np.size(value) > MAX_VECTOR:
            raise ValueError(f"state value {name!r} has more than {MAX_VECTOR} elements")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"state value {name!r} is not a vector of numbers") from None
        if arr.ndim > 2 or not np.isfinite(arr).all():
            raise ValueError(f"state value {name!r} must be a vector (or matrix) of finite numbers")
        return arr
    raise ValueError(f"state value {name!r} is a {type(value).__name__}; programs read numbers, truth values "
                     "and vectors of numbers")


def show(v: Any) -> str:
    """A value as traces and error messages print it (vectors cut after 12 elements, numbers to 4 digits)."""
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(show(x) for x in v.ravel()[:12]) + (", …" if v.size > 12 else "") + "]"
    if isinstance(v, float | np.floating):
        return f"{float(v):.4g}"
    return str(v)


def arith(v: Any, node, decl: Declaration) -> Any:
    """``v`` if it may take part in arithmetic (truth values may not)."""
    if isinstance(v, bool | np.bool_):
        raise decl.error("arithmetic on a truth value", node)
    return v


def finite(v: Any, node, decl: Declaration) -> Any:
    """``v`` if every number in it is finite (NaN and infinity never enter a decision silently)."""
    if type(v) is float or type(v) is np.float64:  # the common case, without building an array
        if math.isfinite(v):
            return v
        raise decl.error(f"the result is not a finite number ({show(v)})", node)
    if isinstance(v, bool | np.bool_):
        return v
    arr = np.asarray(v)
    if arr.dtype.kind in "fc" and not np.isfinite(arr).all():
        raise decl.error(f"the result is not a finite number ({show(v)})", node)
    return v


def truth(value: Any, node, decl: Declaration) -> bool:
    """A truth value (a one-element vector counts as its element)."""
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise decl.error("a vector is not a truth value; compare its elements instead", node)
        value = value.item()
    return bool(value)


def number(value: Any, node, decl: Declaration) -> float:
    """A number (a one-element vector counts as its element; truth values are not numbers)."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.item()
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise decl.error(f"expected a number, got {show(value)}", node)
    return float(value)


def compare(op: str, a: Any, b: Any, node, decl: Declaration) -> bool:
    """``a op b``: ``in`` tests membership (to 1e-8), ``==``/``!=`` compare element-wise, the rest numbers."""
    if _SCALAR.get(type(a)) and _SCALAR.get(type(b)) and op != "in":  # two plain numbers: no arrays needed
        if op in ("==", "!="):
            same = abs(float(a) - float(b)) <= 1e-08 + 1e-05 * abs(float(b))  # numpy.isclose's tolerance
            return same if op == "==" else not same
        return bool(_ORDER[op](float(a), float(b)))
    if op == "in":
        container = np.asarray(b, dtype=float)
        item = np.asarray(a, dtype=float)
        if container.ndim == 1 and item.ndim == 0:  # numpy.isclose's tolerance, without its overhead
            return bool((np.abs(container - item) <= 1e-08 + 1e-05 * np.abs(item)).any())
        if container.ndim == 2 and item.ndim == 1 and container.shape[1] == item.size:
            return bool(np.isclose(container, item).all(axis=1).any())
        raise decl.error(f"cannot test {show(a)} in {show(b)}", node)
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape and x.size != 1 and y.size != 1:
        raise decl.error(f"cannot compare {show(a)} with {show(b)}: sizes differ", node)
    if op in ("==", "!="):
        same = bool(np.isclose(x, y).all())
        return same if op == "==" else not same
    if x.size != 1 or y.size != 1:
        raise decl.error(f"'{op}' compares numbers, not vectors", node)
    return bool(_ORDER[op](float(x.reshape(-1)[0]), float(y.reshape(-1)[0])))  # a one-element vector is its element


def as_index(v: float) -> int:
    """A vector index: a whole number (``IndexError`` otherwise, which the evaluator locates)."""
    if not np.isfinite(v) or v != int(v):
        raise IndexError(f"index {v:g} is not a whole number")
    return int(v)
