"""Editing floor plans that are real SLAM maps: crop a part, close the gaps of dotted walls, find leaks."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from piprl.errors import BadValue
from piprl.world.floorplan import CellClass, FloorPlan, classify_obstacles


def reclassify(cells: np.ndarray) -> np.ndarray:
    """Walls and furniture anew: an obstacle is a wall when it reaches the grid's edge directly or through
    unmapped (unknown) space, which is where a SLAM map's outer walls end; islands in the open are furniture."""
    unknown = cells == CellClass.UNKNOWN
    obstacle = (cells == CellClass.WALL) | (cells == CellClass.FURNITURE)
    out = classify_obstacles(obstacle | unknown)
    out[unknown] = CellClass.UNKNOWN
    free = ~obstacle & ~unknown
    out[free] = cells[free]  # navigable and border stay as they were
    return out


def crop(plan: FloorPlan, x0_m: float, y0_m: float, x1_m: float, y1_m: float) -> FloorPlan:
    """The cells whose centres lie in the box (world metres, corners in any order), walls reclassified.

    Raises:
        ValueError: the box holds no cell of the plan.
    """
    xa, xb = sorted((x0_m, x1_m))
    ya, yb = sorted((y0_m, y1_m))
    X, Y = plan.cell_centres_m
    inside = (X >= xa) & (X <= xb) & (Y >= ya) & (Y <= yb)
    if not inside.any():
        x_lo, x_hi, y_lo, y_hi = plan.extent_m
        raise BadValue(f"the crop {xa:g},{ya:g},{xb:g},{yb:g} holds no cell of {plan.name or 'the plan'} "
                         f"(it spans x {x_lo:.2f} to {x_hi:.2f} m, y {y_lo:.2f} to {y_hi:.2f} m)")
    rows, cols = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    origin = (float(X[r0, c0]), float(Y[r0, c0]))
    return FloorPlan(reclassify(plan.cells[r0:r1, c0:c1].copy()), plan.resolution_m, origin, plan.name)


def close_gaps(plan: FloorPlan, gap_m: float) -> FloorPlan:
    """Fill gaps up to ``gap_m`` wide between obstacle cells (a morphological closing with a disc of that
    diameter), so that the dotted walls of a laser map become solid walls for the robot and the radio."""
    if not np.isfinite(gap_m) or gap_m <= 0:
        raise BadValue(f"gap_m must be a finite number above 0, got {gap_m}")
    radius = max(1, int(np.ceil(gap_m / plan.resolution_m / 2)))
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    disc = xx**2 + yy**2 <= radius**2 + radius  # the digital disc that keeps its diagonals (3 × 3 for radius 1)
    # unmapped space counts as solid here: a dotted wall between a room and the unknown is still a wall
    solid = ~plan.free
    # pad so that the closing does not erode obstacles at the grid's edge
    closed = ndimage.binary_closing(np.pad(solid, radius, mode="edge"), disc)[radius:-radius, radius:-radius]
    cells = plan.cells.copy()
    cells[closed & plan.free] = CellClass.WALL  # only floor is filled; walls and furniture are reclassified below
    return FloorPlan(reclassify(cells), plan.resolution_m, plan.origin_m, plan.name)


def drop_specks(plan: FloorPlan, max_area_m2: float) -> FloorPlan:
    """Obstacle islands smaller than ``max_area_m2`` (laser speckle) become open floor."""
    labels, n = ndimage.label(plan.mask("furniture"))
    if not n:
        return plan
    area = np.bincount(labels.ravel()) * plan.resolution_m**2
    small = (area < max_area_m2)[labels] & (labels > 0)
    cells = plan.cells.copy()
    cells[small] = CellClass.NAVIGABLE
    return FloorPlan(cells, plan.resolution_m, plan.origin_m, plan.name)


def drop_narrow_floor(plan: FloorPlan, min_width_m: float) -> FloorPlan:
    """Open floor narrower than ``min_width_m`` (the streaks a laser leaves through doorways and windows into
    unmapped space) becomes unknown: a morphological opening of the free cells with a disc that wide."""
    radius = max(1, int(np.ceil(min_width_m / plan.resolution_m / 2)))
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    wide = ndimage.binary_opening(plan.free, xx**2 + yy**2 <= radius**2)
    cells = plan.cells.copy()
    cells[plan.free & ~wide] = CellClass.UNKNOWN
    return FloorPlan(reclassify(cells), plan.resolution_m, plan.origin_m, plan.name)


def inspect(plan: FloorPlan) -> list[str]:
    """Warnings about a floor plan as a building for the robot and the radio (empty when none apply)."""
    out = []
    walls = plan.mask("wall")
    if not (walls | plan.mask("furniture")).any():
        out.append("it has no walls or furniture: every ray crosses it unhindered")
    rim = np.zeros(plan.shape, dtype=bool)
    rim[[0, -1], :], rim[:, [0, -1]] = True, True
    edge = plan.free & rim
    if edge.any():
        out.append(f"open floor reaches the grid's edge in {int(edge.sum())} cells: the robot stops there and "
                   "rays leave the building (crop inside the walls, or close the outline)")
    labels, n = ndimage.label(plan.mask("furniture"))
    if n:
        sizes = np.bincount(labels.ravel())[1:] * plan.resolution_m**2
        specks = int((sizes < 0.01).sum())
        if specks > 50 and specks > 0.5 * n:
            out.append(f"{specks} of its {n} obstacle islands are under 0.01 m²: laser speckle (piprl maps crop "
                       "--drop-specks 0.01) or dotted walls whose gaps the radio passes through (--close-gaps 0.15)")
    return out
