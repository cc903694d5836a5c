"""Frontier exploration on the SLAM map: the nearest reachable boundary between explored and unexplored floor."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from piprl.navigation.inflation import box_round, inflated_at
from piprl.navigation.planner import distance_field
from piprl.navigation.simulator import WinSimulator

_BANDS_M = (4.0, 8.0, 16.0)  # Fast Marching's reach, tried in turn before the whole map
_BAND_MARGIN_M = 0.5


def frontier_waypoint(sim: WinSimulator, min_distance_m: float = 1.0, rng: np.random.Generator | None = None,
                      avoid: Sequence[tuple[float, float]] = (), avoid_m: float = 0.5) -> tuple[float, float] | None:
    """The closest frontier cell (by path length over the planning map) at least ``min_distance_m`` away.

    A frontier cell is explored, not an obstacle, and next to an unexplored cell. Returns None when the
    map has no reachable frontier that far left. A nearer one is never chosen: the Option would arrive at
    once, and where the depth camera cannot see the unexplored cell from there (a wall's face grazed by every
    ray) it stays a frontier, and an explorer sent back to it turns on the spot for the rest of the episode.
    Frontier cells within ``avoid_m`` of a point of ``avoid`` (world metres: goals the robot could not get to)
    are skipped. Ties are broken by ``rng`` when given.
    """
    explored = sim.slam.explored
    obstacles = sim.obstacles()
    rows, cols = _frontier_cells(explored, obstacles)
    # the few cells next to the unexplored are tested for clearance and avoidance, not the whole map
    keep = ~inflated_at(obstacles, rows, cols, 0.15, sim.plan.resolution_m)
    if len(avoid):
        X, Y = (a[rows, cols] for a in sim.plan.cell_centres_m)
        for ax, ay in avoid:
            keep &= np.hypot(X - ax, Y - ay) > avoid_m
    if not keep.any():
        return None
    frontier = np.zeros(explored.shape, dtype=bool)
    frontier[rows[keep], cols[keep]] = True
    pose = sim.pose_estimate
    rc = sim.planner.grid_cell(pose.x_m, pose.y_m)  # a pose estimate past a cropped map's edge: its nearest cell
    h, w = sim.plan.shape
    blocked = sim.inflated.soft(0, h, 0, w).copy()
    blocked[rc] = False
    for narrow_m in (*_BANDS_M, None):
        # the nearest frontier is usually close: march only as far as it, which gives exactly the distances
        # the whole march gives up to there (a margin keeps clear of the band's edge)
        dist = _distances(blocked, rc, sim.plan.resolution_m, narrow_m)
        candidates = frontier & np.isfinite(dist) & (dist >= min_distance_m)
        nearest = dist[candidates].min() if candidates.any() else np.inf
        if narrow_m is None or nearest + 1e-9 < narrow_m - _BAND_MARGIN_M:
            break
    if not candidates.any():
        return None
    d = np.where(candidates, dist, np.inf)
    best = np.flatnonzero(d.ravel() <= d.min() + 1e-9)
    i = int(best[rng.integers(len(best))]) if rng is not None else int(best[0])
    x, y = sim.plan.cell_to_world(*np.unravel_index(i, d.shape))
    return float(x), float(y)


def _frontier_cells(explored: np.ndarray, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the explored free cells next to an unexplored one (4-connected), looked for in the
    box of explored cells and the ring round it: the rest of the map holds none."""
    rows_any, cols_any = np.flatnonzero(explored.any(axis=1)), np.flatnonzero(explored.any(axis=0))
    if not len(rows_any):
        return rows_any, cols_any
    h, w = explored.shape
    r0, r1 = max(0, int(rows_any[0]) - 1), min(h, int(rows_any[-1]) + 2)
    c0, c1 = max(0, int(cols_any[0]) - 1), min(w, int(cols_any[-1]) + 2)
    seen = explored[r0:r1, c0:c1]
    rows, cols = np.nonzero(seen & ~obstacles[r0:r1, c0:c1] & ndimage.binary_dilation(~seen))
    return rows + r0, cols + c0


def _distances(blocked: np.ndarray, rc: tuple[int, int], resolution_m: float, narrow_m: float | None) -> np.ndarray:
    """``(H, W)`` Fast-Marching distances from ``rc`` over the unblocked cells, as far as ``narrow_m`` (``inf``
    beyond). A band's march runs on the box round ``rc`` that holds it: no way shorter than the band leaves the
    box, so the distances are the whole map's, and the march sets up 33,000 cells for a 4 m band instead of a
    480 × 480 map's 230,000 (about 3× faster)."""
    if narrow_m is None:
        return distance_field(blocked, rc, resolution_m)
    # the box reaches past the band: a march's distances may fall a little short of the straight line's
    k = math.ceil((narrow_m + _BAND_MARGIN_M) / resolution_m)
    r0, r1, c0, c1 = box_round(rc, rc, k, blocked.shape)
    out = np.full(blocked.shape, np.inf)
    out[r0:r1, c0:c1] = distance_field(blocked[r0:r1, c0:c1], (rc[0] - r0, rc[1] - c0), resolution_m,
                                       narrow_m=narrow_m)
    return out
