"""Compiled ray marching on occupancy grids: the depth sensor's first hits and SLAM's scan integration.

Each loop does the arithmetic of the NumPy code it replaced, operation for operation and in the same order
(ray directions are computed by the caller, with NumPy), so the readings and maps agree bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def nearest_cell(x_m: float, y_m: float, origin_x_m: float, origin_y_m: float, res_m: float) -> tuple[int, int]:
    """The nearest cell ``(row, col)`` of a world point (``FloorPlan.world_to_cell``, the same rounding)."""
    return int(np.rint((origin_y_m - y_m) / res_m)), int(np.rint((x_m - origin_x_m) / res_m))


@njit(cache=True, nogil=True)
def first_hits(blocked: np.ndarray, origin_x_m: float, origin_y_m: float, res_m: float, x_m: float, y_m: float,
               cos: np.ndarray, sin: np.ndarray, ranges_m: np.ndarray, max_range_m: float) -> np.ndarray:
    """``(N,)`` distance along each ray ``(cos[i], sin[i])`` from ``(x_m, y_m)`` to its first sample (at
    ``ranges_m``, increasing) in a blocked cell, ``max_range_m`` when none is (and at most ``max_range_m``).

    ``blocked`` is the ``(H + 2, W + 2)`` grid with a blocked ring round the map; samples off it read the ring.
    """
    hp, wp = blocked.shape
    out = np.empty(len(cos))
    for i in range(len(cos)):
        d = max_range_m
        for j in range(len(ranges_m)):
            r, c = nearest_cell(x_m + cos[i] * ranges_m[j], y_m + sin[i] * ranges_m[j], origin_x_m, origin_y_m,
                                res_m)
            if blocked[min(max(r + 1, 0), hp - 1), min(max(c + 1, 0), wp - 1)]:
                d = ranges_m[j]
                break
        out[i] = min(d, max_range_m)
    return out


@njit(cache=True, nogil=True)
def integrate_scan(logodds: np.ndarray, explored: np.ndarray, mark: np.ndarray, origin_x_m: float,
                   origin_y_m: float, res_m: float, x_m: float, y_m: float, cos: np.ndarray, sin: np.ndarray,
                   steps_m: np.ndarray, scan_m: np.ndarray, max_range_m: float, miss: np.float32, hit: np.float32,
                   clamp: np.float32, obstacle: np.float32) -> np.ndarray:
    """Ray-cast one scan into ``logodds`` (``(H, W)`` float32) and ``explored`` in place; return the sorted flat
    indices of the cells that turned obstacle or free.

    Ray ``i`` leaves ``(x_m, y_m)`` along ``(cos[i], sin[i])``; its samples at ``steps_m`` shorter than the reading
    ``scan_m[i]`` less half a cell mark their cells passed through (``miss``, once per cell and scan), and a
    reading short of ``max_range_m`` marks its end cell hit (``hit``, once per cell; after the misses). The touched
    cells are then clamped to ``±clamp``. ``mark`` is an ``(H, W)`` uint8 scratch grid of zeros, left as found.
    """
    h, w = logodds.shape
    touched = np.empty(len(cos) * len(steps_m) + len(cos), dtype=np.int64)
    n_free = 0
    for i in range(len(cos)):
        for j in range(len(steps_m)):
            if not steps_m[j] < scan_m[i] - res_m / 2:
                break  # the steps grow: no later one passes either
            r, c = nearest_cell(x_m + cos[i] * steps_m[j], y_m + sin[i] * steps_m[j], origin_x_m, origin_y_m, res_m)
            if 0 <= r < h and 0 <= c < w and mark[r, c] == 0:
                mark[r, c] = 1
                touched[n_free] = r * w + c
                n_free += 1
    n = n_free
    for i in range(len(cos)):
        if scan_m[i] < max_range_m - 1e-6:
            r, c = nearest_cell(x_m + cos[i] * scan_m[i], y_m + sin[i] * scan_m[i], origin_x_m, origin_y_m, res_m)
            if 0 <= r < h and 0 <= c < w and mark[r, c] & 2 == 0:
                if mark[r, c] == 0:
                    touched[n] = r * w + c
                    n += 1
                mark[r, c] |= 2
    was = np.empty(n, dtype=np.bool_)
    for k in range(n):
        was[k] = logodds[touched[k] // w, touched[k] % w] > obstacle
    for k in range(n):
        r, c = touched[k] // w, touched[k] % w
        if mark[r, c] & 1:
            logodds[r, c] += miss
        if mark[r, c] & 2:
            logodds[r, c] += hit
        explored[r, c] = True
        mark[r, c] = 0
    changed = np.empty(n, dtype=np.int64)
    m = 0
    for k in range(n):
        r, c = touched[k] // w, touched[k] % w
        logodds[r, c] = min(max(logodds[r, c], -clamp), clamp)
        if (logodds[r, c] > obstacle) != was[k]:
            changed[m] = touched[k]
            m += 1
    return np.sort(changed[:m])


@njit(cache=True, nogil=True)
def first_contact(clearance_m: np.ndarray, origin_x_m: float, origin_y_m: float, res_m: float, x_m: float,
                  y_m: float, wx_m: float, wy_m: float, n: int, radius_m: float) -> int:
    """The first of the sub-steps ``(i + 1) / n`` of the move from ``(x_m, y_m)`` by ``(wx_m, wy_m)`` whose point's
    cell has less than ``radius_m`` clearance (``clearance_m``, ``(H, W)``; 0 off the grid), -1 when none has."""
    h, w = clearance_m.shape
    for i in range(n):
        t = (i + 1) / n
        r, c = nearest_cell(x_m + t * wx_m, y_m + t * wy_m, origin_x_m, origin_y_m, res_m)
        if (clearance_m[r, c] if 0 <= r < h and 0 <= c < w else 0.0) < radius_m:
            return i
    return -1
