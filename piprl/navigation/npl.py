"""Normalised path length: the fewest F/L/R actions from a start pose to a target, by breadth-first search."""

from __future__ import annotations

import math

import numpy as np

from piprl.errors import BadValue
from piprl.world.floorplan import ROBOT_RADIUS_M, FloorPlan
from piprl.world.robot import HEADINGS, Pose


def _shift(mask: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``out[r, c] = mask[r - dr, c - dc]`` (False where that falls off the grid)."""
    out = np.zeros_like(mask)
    h, w = mask.shape
    rs, rd = (slice(0, h - dr), slice(dr, h)) if dr >= 0 else (slice(-dr, h), slice(0, h + dr))
    cs, cd = (slice(0, w - dc), slice(dc, w)) if dc >= 0 else (slice(-dc, w), slice(0, w + dc))
    out[rd, cd] = mask[rs, cs]
    return out


def fewest_actions(plan: FloorPlan, start: Pose, target_xy: tuple[float, float], success_radius_m: float = 0.5,
                   radius_m: float = ROBOT_RADIUS_M, step_m: float = 0.25, max_actions: int = 2000) -> int:
    """The fewest actions from ``start`` until the robot is within ``success_radius_m`` of the target.

    Breadth-first search over (cell, heading) states on the true map with noiseless motion: L/R change
    the heading by 10°, F moves ``step_m`` along it, rounded to the 5 cm grid, and is allowed only if the
    robot's disc clears obstacles at every 5 cm of the move. The start heading is rounded to 10°. Returns
    ``max_actions`` if the target cannot be reached. The rounding makes the count exact to about one
    action per 20 forward moves.
    """
    res = plan.resolution_m
    free = plan.traversable(radius_m)
    X, Y = plan.cell_centres_m
    goal = np.hypot(X - target_xy[0], Y - target_xy[1]) <= success_radius_m
    if math.hypot(start.x_m - target_xy[0], start.y_m - target_xy[1]) <= success_radius_m:
        return 0
    r0, c0 = plan.world_to_cell(start.x_m, start.y_m)
    # crop to the free region's bounding box (plus a margin) to keep the arrays small
    rows, cols = np.nonzero(free)
    r_lo, r_hi, c_lo, c_hi = rows.min() - 1, rows.max() + 2, cols.min() - 1, cols.max() + 2
    free, goal = free[r_lo:r_hi, c_lo:c_hi], goal[r_lo:r_hi, c_lo:c_hi]
    r0, c0 = int(r0) - r_lo, int(c0) - c_lo
    if not (0 <= r0 < free.shape[0] and 0 <= c0 < free.shape[1]) or not free[r0, c0]:
        raise BadValue(f"start ({start.x_m:.2f}, {start.y_m:.2f}) is not traversable")

    n_sub = max(1, round(step_m / res))
    moves, can_move = [], []
    for k in range(HEADINGS):
        th = math.radians(k * 360 / HEADINGS)
        dc, dr = math.cos(th) * step_m / res, -math.sin(th) * step_m / res  # rows grow downwards
        moves.append((round(dr), round(dc)))
        ok = free.copy()  # cells from which the whole move stays clear
        for j in range(1, n_sub + 1):
            ok &= _shift(free, -round(dr * j / n_sub), -round(dc * j / n_sub))
        can_move.append(ok)

    k0 = round((start.heading_deg % 360) / (360 / HEADINGS)) % HEADINGS
    seen = np.zeros((HEADINGS, *free.shape), dtype=bool)
    frontier = np.zeros_like(seen)
    frontier[k0, r0, c0] = seen[k0, r0, c0] = True
    for n in range(1, max_actions + 1):
        nxt = np.roll(frontier, 1, axis=0) | np.roll(frontier, -1, axis=0)
        for k, (dr, dc) in enumerate(moves):
            nxt[k] |= _shift(frontier[k] & can_move[k], dr, dc)
        nxt &= ~seen
        if not nxt.any():
            return max_actions
        if (nxt & goal[None]).any():
            return n
        seen |= nxt
        frontier = nxt
    return max_actions


def npl(actions_taken: int, fewest: int) -> float:
    """Actions taken over the fewest possible (a failure counts with the horizon as ``actions_taken``)."""
    return actions_taken / max(fewest, 1)
