"""Compiled inner loops of the waypoint Option: sampled segments tested against a grid, the steepest way down a
distance field, and the controller's straight runs.

Each loop does the arithmetic of the NumPy or plain-Python code it replaced, operation for operation and in the
same order, so it answers bit for bit the same (``math`` here calls the C library, as CPython's ``math`` and
NumPy's ``cos``, ``sin``, ``hypot`` do; NumPy's ``arctan2`` does not, so bearings are computed by the caller).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from piprl.world.raycast import nearest_cell


@njit(cache=True, nogil=True)
def _segment_clear(grid: np.ndarray, r0: int, c0: int, origin_x_m: float, origin_y_m: float, res_m: float,
                   x: float, y: float, dx: float, dy: float, n: int, here_r: int, here_c: int) -> bool:
    h, w = grid.shape
    for i in range(n):
        t = (i + 1) / n
        r, c = nearest_cell(x + t * dx, y + t * dy, origin_x_m, origin_y_m, res_m)
        if r == here_r and c == here_c:
            continue
        rr, cc = r - r0, c - c0
        if rr < 0 or rr >= h or cc < 0 or cc >= w or grid[rr, cc]:
            return False
    return True


@njit(cache=True, nogil=True)
def cells_in_view(soft: np.ndarray, r0: int, c0: int, origin_x_m: float, origin_y_m: float, res_m: float,
                  x_m: float, y_m: float, here_r: int, here_c: int, cells: np.ndarray) -> np.ndarray:
    """``(K,)`` whether the straight segment from ``(x_m, y_m)`` to the centre of each map cell of ``cells``
    (``(K, 2)``) stays clear of ``soft``, an ``(h, w)`` window of the map whose first cell is ``(r0, c0)``.

    Every segment is sampled at the fractions ``(i + 1) / n``, ``i < n``, with ``n`` twice the longest segment in
    cells (at least 2). A sample blocks when its nearest cell is True in ``soft`` or off the window, unless it is
    the cell ``(here_r, here_c)`` where the robot stands; a segment's test stops at its first blocked sample.
    """
    k = len(cells)
    gx, gy = np.empty(k), np.empty(k)
    longest = 0.0
    for j in range(k):
        gx[j] = origin_x_m + cells[j, 1] * res_m
        gy[j] = origin_y_m - cells[j, 0] * res_m
        longest = max(longest, math.hypot(gx[j] - x_m, gy[j] - y_m))
    n = max(2, math.ceil(2 * longest / res_m))
    out = np.empty(k, dtype=np.bool_)
    for j in range(k):
        out[j] = _segment_clear(soft, r0, c0, origin_x_m, origin_y_m, res_m, x_m, y_m, gx[j] - x_m, gy[j] - y_m, n,
                                here_r, here_c)
    return out


@njit(cache=True, nogil=True)
def steepest_descent(distance: np.ndarray, r: int, c: int, max_cells: int) -> np.ndarray:
    """``(K, 2)`` cells of the steepest way down ``distance`` (``(h, w)``) from ``(r, c)``, at most ``max_cells``.

    8-connected: each cell is the neighbour with the least distance, the first of equals in row-major order, and
    strictly less than the cell it follows; the way ends where no neighbour is lower.
    """
    h, w = distance.shape
    out = np.empty((max_cells, 2), dtype=np.int64)
    k = 0
    while k < max_cells:
        best, nr, nc = distance[r, c], -1, -1
        for rr in range(r - 1, r + 2):
            if 0 <= rr < h:
                for cc in range(c - 1, c + 2):
                    if 0 <= cc < w and (rr != r or cc != c) and distance[rr, cc] < best:
                        best, nr, nc = distance[rr, cc], rr, cc
        if nr < 0:
            break
        out[k, 0], out[k, 1] = nr, nc
        r, c, k = nr, nc, k + 1
    return out[:k]


@njit(cache=True, nogil=True)
def forward_poses(x_m: float, y_m: float, heading_deg: float, step_m: float, n: int) -> np.ndarray:
    """``(n, 3)`` poses ``(x_m, y_m, heading_deg)`` after each of ``n`` exact forward steps of ``step_m``."""
    out = np.empty((n, 3))
    x, y, h = x_m, y_m, heading_deg
    for i in range(n):
        th = math.radians(h)
        x, y, h = x + math.cos(th) * step_m, y + math.sin(th) * step_m, -((180.0 - h) % 360.0) + 180.0
        out[i, 0], out[i, 1], out[i, 2] = x, y, h
    return out


@njit(cache=True, nogil=True)
def first_stop(poses: np.ndarray, m: int, window: tuple[int, int, int, int], map_shape: tuple[int, int],
               margin_cells: int, distance: np.ndarray, soft: np.ndarray, hard: np.ndarray, aim_x_m: float,
               aim_y_m: float, step_m: float, step_samples: int, origin_x_m: float, origin_y_m: float,
               res_m: float) -> int:
    """The first of ``poses[:m]`` (``(N, 3)``, :func:`forward_poses`) from which the controller would not step on
    towards its aim (``m`` when none): the pose's cell is off the field (``margin_cells`` inside the window's
    edges that are not the map's) or cannot reach the goal, the aim is out of view (on ``soft``), or the next
    step is not clear (on ``hard``, sampled ``step_samples`` times)."""
    r0, r1, c0, c1 = window
    h, w = map_shape
    k = margin_cells
    for i in range(m):
        x, y = poses[i, 0], poses[i, 1]
        r, c = nearest_cell(x, y, origin_x_m, origin_y_m, res_m)
        inside = (r0 <= r < r1 and c0 <= c < c1 and (r0 == 0 or r - k >= r0) and (r1 == h or r + k < r1)
                  and (c0 == 0 or c - k >= c0) and (c1 == w or c + k < c1))
        if not inside or not np.isfinite(distance[r - r0, c - c0]):
            return i
        n = max(2, math.ceil(2 * math.hypot(aim_x_m - x, aim_y_m - y) / res_m))
        if not _segment_clear(soft, r0, c0, origin_x_m, origin_y_m, res_m, x, y, aim_x_m - x, aim_y_m - y, n, r, c):
            return i
        th = math.radians(poses[i, 2])
        if not _segment_clear(hard, r0, c0, origin_x_m, origin_y_m, res_m, x, y, math.cos(th) * step_m,
                              math.sin(th) * step_m, step_samples, r, c):
            return i
    return m


@njit(cache=True, nogil=True)
def steps_clear(hard: np.ndarray, r0: int, c0: int, origin_x_m: float, origin_y_m: float, res_m: float,
                x_m: float, y_m: float, headings_deg: np.ndarray, step_m: float, samples: int) -> np.ndarray:
    """``(K,)`` whether a step of ``step_m`` from ``(x_m, y_m)`` along each of ``headings_deg`` stays clear of
    ``hard`` (a window as in :func:`cells_in_view`; the robot's own cell never blocks), sampled ``samples`` times."""
    here_r, here_c = nearest_cell(x_m, y_m, origin_x_m, origin_y_m, res_m)
    out = np.empty(len(headings_deg), dtype=np.bool_)
    for k in range(len(headings_deg)):
        th = math.radians(headings_deg[k])
        out[k] = _segment_clear(hard, r0, c0, origin_x_m, origin_y_m, res_m, x_m, y_m, math.cos(th) * step_m,
                                math.sin(th) * step_m, samples, here_r, here_c)
    return out


@njit(cache=True, nogil=True)
def reaches(free: np.ndarray, r: int, c: int, goal: np.ndarray) -> bool:
    """Whether 4-connected ``free`` cells (``(H, W)`` bool) join cell ``(r, c)`` to any cell of ``goal`` (``(H, W)``
    bool): a flood fill from ``(r, c)`` that stops at the first goal cell. Fast Marching's front reaches a cell
    exactly when this holds (its stencil steps along the grid's axes)."""
    h, w = free.shape
    if not free[r, c]:
        return False
    seen = np.zeros((h, w), dtype=np.bool_)
    queue = np.empty(h * w, dtype=np.int64)
    queue[0], seen[r, c] = r * w + c, True
    head, tail = 0, 1
    while head < tail:
        cell = queue[head]
        head += 1
        i, j = cell // w, cell % w
        if goal[i, j]:
            return True
        for ii, jj in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
            if 0 <= ii < h and 0 <= jj < w and free[ii, jj] and not seen[ii, jj]:
                seen[ii, jj] = True
                queue[tail] = ii * w + jj
                tail += 1
    return False


@njit(cache=True, nogil=True)
def clear_run_m(obstacle: np.ndarray, offsets: np.ndarray, origin_x_m: float, origin_y_m: float, res_m: float,
                x_m: float, y_m: float, cos: float, sin: float, samples: int, none_m: float) -> float:
    """How far from ``(x_m, y_m)`` along ``(cos, sin)`` the samples every ``res_m`` (``1 .. samples``) stay where
    the disc ``offsets`` (``(D, 2)`` cells) round their cell holds no cell of ``obstacle`` (``(H, W)``; the grid's
    outside counts as one): the last clear sample's distance, 0 when the first is blocked and ``none_m`` when
    none is."""
    h, w = obstacle.shape
    for j in range(1, samples + 1):
        s = j * res_m
        r, c = nearest_cell(x_m + s * cos, y_m + s * sin, origin_x_m, origin_y_m, res_m)
        for d in range(len(offsets)):
            rr, cc = r + offsets[d, 0], c + offsets[d, 1]
            if not (0 <= rr < h and 0 <= cc < w) or obstacle[rr, cc]:
                return (j - 1) * res_m
    return none_m


@njit(cache=True, nogil=True)
def stamp_discs(counts: np.ndarray, inflated: np.ndarray, rows: np.ndarray, cols: np.ndarray, offsets: np.ndarray,
                delta: int) -> None:
    """Add ``delta`` to ``counts`` over the disc ``offsets`` (``(D, 2)``) round each cell ``(rows[i], cols[i])``
    (already shifted into the padded grid), and set ``inflated`` to ``counts > 0`` where they changed."""
    for i in range(len(rows)):
        for d in range(len(offsets)):
            r, c = rows[i] + offsets[d, 0], cols[i] + offsets[d, 1]
            counts[r, c] += delta
            inflated[r, c] = counts[r, c] > 0
