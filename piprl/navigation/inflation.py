"""Obstacle maps inflated by the robot radius with the robot's own collision test, kept current cell by cell."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from piprl.navigation.kernels import stamp_discs


def box_round(a: tuple[int, int], b: tuple[int, int], margin_cells: int, shape: tuple[int, int]
              ) -> tuple[int, int, int, int]:
    """``(r0, r1, c0, c1)``: the box holding cells ``a`` and ``b`` grown by ``margin_cells``, cut to a grid of
    ``shape`` (rows ``r0 <= r < r1``, columns ``c0 <= c < c1``)."""
    h, w = shape
    return (max(0, min(a[0], b[0]) - margin_cells), min(h, max(a[0], b[0]) + margin_cells + 1),
            max(0, min(a[1], b[1]) - margin_cells), min(w, max(a[1], b[1]) + margin_cells + 1))


def _disc(radius_m: float, resolution_m: float) -> np.ndarray:
    """``(2k+1, 2k+1)`` bool: offsets whose cell lies within ``radius_m`` of a cell centre (edge to centre)."""
    k = max(0, math.ceil(radius_m / resolution_m + 0.5))
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
    return (np.sqrt(yy**2 + xx**2) - 0.5) * resolution_m < radius_m


def inflate(obstacle: np.ndarray, radius_m: float, resolution_m: float) -> np.ndarray:
    """``(H, W)`` bool: cells where a disc of ``radius_m`` centred on the cell overlaps an obstacle cell.

    The same test as :meth:`FloorPlan.traversable` (a cell is free when its centre is at least ``radius_m``
    from every obstacle cell's edge; the outside of the grid is an obstacle), so on the true map
    ``inflate(~plan.free, r, res) == ~plan.traversable(r)`` cell for cell.
    """
    disc = _disc(radius_m, resolution_m)
    k = disc.shape[0] // 2
    padded = np.pad(obstacle, k, constant_values=True)
    return ndimage.binary_dilation(padded, structure=disc)[k:k + obstacle.shape[0], k:k + obstacle.shape[1]]


def disc_offsets(radius_m: float, resolution_m: float) -> np.ndarray:
    """``(D, 2)`` row and column offsets of the cells whose obstacle :func:`inflate` counts against a cell."""
    disc = _disc(radius_m, resolution_m)
    return np.argwhere(disc) - disc.shape[0] // 2


def inflated_at(obstacle: np.ndarray, rows: np.ndarray, cols: np.ndarray, radius_m: float,
                resolution_m: float) -> np.ndarray:
    """``(K,)`` bool: :func:`inflate` at the cells ``(rows, cols)`` only (each tested against the disc's cells)."""
    offsets = disc_offsets(radius_m, resolution_m)
    r, c = rows[:, None] + offsets[:, 0], cols[:, None] + offsets[:, 1]
    h, w = obstacle.shape
    inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    return np.where(inside, obstacle[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)], True).any(axis=1)


class InflatedMap:
    """An obstacle map and its inflation: ``soft`` by ``radius_m + berth_m``, ``hard`` by ``radius_m - squeeze_m``,
    updated as cells turn obstacle or free.

    Each inflated cell keeps the number of obstacle cells whose disc covers it, so a change costs one disc
    stamp instead of a new dilation of the whole map; the grid's outside counts as an obstacle.

    Args:
        obstacle: ``(H, W)`` bool initial obstacle cells.
        radius_m: the robot radius.
        resolution_m: the cell size.
        squeeze_m: ``hard`` inflates by ``radius_m - squeeze_m``.
        berth_m: ``soft`` inflates by ``radius_m + berth_m``; with both 0, ``soft`` and ``hard`` are one map.
    """

    def __init__(self, obstacle: np.ndarray, radius_m: float, resolution_m: float, squeeze_m: float = 0.0,
                 berth_m: float = 0.0):
        self.shape = obstacle.shape
        self.resolution_m = resolution_m
        self._discs = [_disc(radius_m + berth_m, resolution_m)]  # the largest first: it sets the ring
        if squeeze_m > 0 or berth_m > 0:
            self._discs.append(_disc(radius_m - squeeze_m, resolution_m))
        self.k = self._discs[0].shape[0] // 2
        k, (h, w) = self.k, self.shape
        cells = np.ones((h + 4 * k, w + 4 * k), dtype=np.int16)  # the outside is an obstacle
        cells[2 * k:-2 * k, 2 * k:-2 * k] = obstacle
        self.obstacle = obstacle.astype(bool).copy()
        self._counts = []
        for disc in self._discs:
            full = ndimage.correlate(cells, disc.astype(np.int16), mode="constant")
            self._counts.append(full[k:-k, k:-k].copy())  # (H + 2k, W + 2k): a k-cell ring round the grid
        self._offsets = [np.argwhere(d) - d.shape[0] // 2 for d in self._discs]
        self._inflated = [counts > 0 for counts in self._counts]  # kept in step with the counts
        for b in self._inflated:
            b.setflags(write=False)
        self.version = 0  # counts the changes: equal versions mean an unchanged map
        self._nearest: tuple[int, np.ndarray] | None = None  # (version, nearest-free-cell table)

    def set(self, cells: np.ndarray, value: bool) -> None:
        """Make the flat-indexed ``cells`` obstacles (``value`` True) or free, updating the inflation."""
        cells = np.asarray(cells, dtype=np.int64)
        flat = self.obstacle.ravel()
        cells = cells[flat[cells] != value]
        if not len(cells):
            return
        flat[cells] = value
        self.version += 1
        r, c = np.divmod(cells, self.shape[1])
        for counts, inflated, offsets in zip(self._counts, self._inflated, self._offsets, strict=True):
            inflated.setflags(write=True)
            stamp_discs(counts, inflated, r + self.k, c + self.k, offsets, 1 if value else -1)
            inflated.setflags(write=False)

    def update(self, cells: np.ndarray, values: np.ndarray) -> None:
        """Make each of the flat-indexed ``cells`` an obstacle or free as the bool ``values`` say."""
        cells, values = np.asarray(cells, dtype=np.int64), np.asarray(values, dtype=bool)
        self.set(cells[values], True)
        self.set(cells[~values], False)

    def soft(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """``(r1 - r0, c1 - c0)`` bool: cells within the robot radius (and the berth) of an obstacle, in a window
        (a read-only view that follows later changes)."""
        k = self.k
        return self._inflated[0][r0 + k:r1 + k, c0 + k:c1 + k]

    def hard(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Like :meth:`soft` with the radius shrunk by the squeeze (no berth): cells the robot believes it would hit."""
        k = self.k
        return self._inflated[-1][r0 + k:r1 + k, c0 + k:c1 + k]

    def nearest_free(self, r: int, c: int) -> tuple[int, int]:
        """The cell nearest to ``(r, c)`` (Euclidean, in cells) that is not ``hard`` (the cell itself when free or
        nothing is). With a current :meth:`nearest_table` it is looked up there."""
        if not self.hard(r, r + 1, c, c + 1)[0, 0]:
            return r, c
        if self._current_table() is None:
            for grow in (8, 32):  # a small window almost always holds it
                r0, r1, c0, c1 = box_round((r, c), (r, c), grow, self.shape)
                blocked = self.hard(r0, r1, c0, c1)
                if not blocked.all():
                    d, (ri, ci) = ndimage.distance_transform_edt(blocked, return_indices=True)
                    # a free cell farther than the window's half-width may lose to one just outside the window
                    if d[r - r0, c - c0] <= grow:
                        return int(ri[r - r0, c - c0]) + r0, int(ci[r - r0, c - c0]) + c0
        table = self.nearest_table()
        return (r, c) if table is None else (int(table[0, r, c]), int(table[1, r, c]))

    def nearest_table(self) -> np.ndarray | None:
        """``(2, H, W)`` the row and column of every cell's :meth:`nearest_free` cell on the map as it is now
        (kept until the map changes), or None when every cell is ``hard``. A map that never changes (fast mode's
        true map) builds it once and looks every cell up in it."""
        if self._current_table() is None:
            h, w = self.shape
            blocked = self.hard(0, h, 0, w)
            if blocked.all():
                return None
            self._nearest = (self.version, ndimage.distance_transform_edt(blocked, return_indices=True)[1])
        return self._nearest[1]

    def _current_table(self) -> np.ndarray | None:
        """The nearest-free table if it was built on the map as it is now, else None."""
        return self._nearest[1] if self._nearest is not None and self._nearest[0] == self.version else None
