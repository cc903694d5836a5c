"""Occupancy floor plans in world metres: free space, clearance, geodesic distance and obstacle polygons."""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from itertools import pairwise
from typing import Literal

import contourpy
import numpy as np
import shapely
import skfmm
from scipy import ndimage

from piprl.errors import BadValue

ROBOT_RADIUS_M = 0.10


class CellClass(IntEnum):
    """What one grid cell holds.

    ``WALL`` and ``FURNITURE`` are both obstacles; the split lets the radio code decide what reflects.
    A Gibson/WAN grid marks every non-navigable cell 0; piprl calls a 0-cell ``WALL`` when it is
    4-connected to the edge of the grid (the building's exterior and the partitions attached to it)
    and ``FURNITURE`` when it is an island enclosed by free space (furniture footprints, pillars).
    """

    WALL = 0
    NAVIGABLE = 1
    BORDER = 2  # free floor on the rim of the navigable area (Gibson/WAN value 2)
    FURNITURE = 3
    UNKNOWN = 4  # not mapped (ROS "unknown"); treated as an obstacle by the robot and the sensors


ObstacleKind = Literal["wall", "furniture", "obstacle"]


@dataclass(frozen=True, eq=False)
class FloorPlan:
    """A 2-D occupancy grid and its world frame.

    Cell ``(row, col)`` has its centre at world ``x = origin_m[0] + col * resolution_m``,
    ``y = origin_m[1] - row * resolution_m`` (metres): rows grow downwards, y grows upwards, as in an
    image shown with north up. The Gibson/WAN grids use ``origin_m = (0, 0)`` and 0.05 m cells, so WAN's
    published transmitter and receiver coordinates apply unchanged.

    Attributes:
        cells: ``(H, W)`` int8 array of :class:`CellClass` values.
        resolution_m: cell side in metres (> 0).
        origin_m: world ``(x, y)`` of the centre of cell ``(0, 0)``, the top-left cell.
        name: a label for messages and figures.
    """

    cells: np.ndarray
    resolution_m: float = 0.05
    origin_m: tuple[float, float] = (0.0, 0.0)
    name: str = ""

    def __post_init__(self) -> None:
        cells = np.asarray(self.cells)
        if cells.ndim != 2 or min(cells.shape) == 0:
            raise BadValue(f"floor plan grid must be a non-empty 2-D array, got shape {cells.shape}")
        bad = ~np.isin(cells, [c.value for c in CellClass])
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise BadValue(f"unknown cell value {cells[r, c]} at row {r}, column {c}")
        if not np.isfinite(self.resolution_m) or self.resolution_m <= 0:
            raise BadValue(f"resolution_m must be > 0, got {self.resolution_m}")
        cells = cells.astype(np.int8)
        cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "origin_m", (float(self.origin_m[0]), float(self.origin_m[1])))

    @property
    def slug(self) -> str:
        """The name made safe for a file name (letters, digits, ``._-``; at most 64 characters). Names come
        from map files and are never used as paths themselves."""
        safe = re.sub(r"[^A-Za-z0-9._-]+", "_", self.name).strip("._")[:64]
        return safe or "plan"

    # ----------------------------------------------------------------------------------- frame
    @property
    def shape(self) -> tuple[int, int]:
        return self.cells.shape  # type: ignore[return-value]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the grid's outer cell edges, metres."""
        h, w = self.shape
        half = self.resolution_m / 2
        x0, y0 = self.origin_m
        return (x0 - half, x0 + (w - 1) * self.resolution_m + half, y0 - (h - 1) * self.resolution_m - half,
                y0 + half)

    def world_to_cell(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Nearest cell ``(row, col)`` of world points; may lie outside the grid (see :meth:`inside`)."""
        col = np.rint((np.asarray(x_m, dtype=float) - self.origin_m[0]) / self.resolution_m).astype(int)
        row = np.rint((self.origin_m[1] - np.asarray(y_m, dtype=float)) / self.resolution_m).astype(int)
        return row, col

    @cached_property
    def grid_frame(self) -> tuple[float, float, float]:
        """``(x_m, y_m, resolution_m)``: the centre of cell ``(0, 0)`` and the cell size, as the compiled grid loops
        (:mod:`piprl.world.raycast`, :mod:`piprl.navigation.kernels`) take them."""
        ox, oy = self.origin_m
        return float(ox), float(oy), float(self.resolution_m)

    def cell_of(self, x_m: float, y_m: float, clip: bool = False) -> tuple[int, int]:
        """:meth:`world_to_cell` for one point, in plain Python (the same rounding: half to even); ``clip`` moves
        the cell onto the grid."""
        ox, oy = self.origin_m
        r, c = round((oy - y_m) / self.resolution_m), round((x_m - ox) / self.resolution_m)
        if clip:
            h, w = self.shape
            r, c = min(max(r, 0), h - 1), min(max(c, 0), w - 1)
        return r, c

    def cell_to_world(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """World ``(x, y)`` in metres of cell centres."""
        x = self.origin_m[0] + np.asarray(col, dtype=float) * self.resolution_m
        y = self.origin_m[1] - np.asarray(row, dtype=float) * self.resolution_m
        return x, y

    def inside(self, row, col) -> np.ndarray:
        h, w = self.shape
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < h) & (col >= 0) & (col < w)

    @cached_property
    def cell_centres_m(self) -> tuple[np.ndarray, np.ndarray]:
        """``(X, Y)``: two ``(H, W)`` arrays of cell-centre coordinates in metres."""
        h, w = self.shape
        return self.cell_to_world(*np.mgrid[0:h, 0:w])

    # ------------------------------------------------------------------------------ occupancy
    @cached_property
    def free(self) -> np.ndarray:
        """``(H, W)`` bool: open floor (navigable or border); what the robot and its sensors see through."""
        return (self.cells == CellClass.NAVIGABLE) | (self.cells == CellClass.BORDER)

    @cached_property
    def navigable(self) -> np.ndarray:
        """``(H, W)`` bool: cells the map's source marked navigable (Gibson value 1; ROS free)."""
        return self.cells == CellClass.NAVIGABLE

    @property
    def navigable_area_m2(self) -> float:
        return float(self.navigable.sum()) * self.resolution_m**2

    def mask(self, kind: ObstacleKind) -> np.ndarray:
        """``(H, W)`` bool mask of one obstacle kind; ``"obstacle"`` is every non-free cell."""
        if kind == "wall":
            return self.cells == CellClass.WALL
        if kind == "furniture":
            return self.cells == CellClass.FURNITURE
        if kind == "obstacle":
            return ~self.free
        raise BadValue(f"unknown obstacle kind {kind!r}; expected 'wall', 'furniture' or 'obstacle'")

    def is_free(self, x_m, y_m) -> np.ndarray:
        """Whether world points lie on free cells; points off the grid are not free."""
        row, col = self.world_to_cell(x_m, y_m)
        ok = self.inside(row, col)
        out = np.zeros(np.shape(row), dtype=bool)
        out[ok] = self.free[row[ok], col[ok]]
        return out

    @cached_property
    def clearance_m(self) -> np.ndarray:
        """``(H, W)`` distance in metres from each cell centre to the nearest obstacle cell's edge.

        Cells beyond the grid count as obstacles. Obstacle cells have clearance 0.
        """
        padded = np.pad(self.free, 1, constant_values=False)
        centre_to_centre = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
        return np.clip((centre_to_centre - 0.5) * self.resolution_m, 0.0, None) * self.free

    def distance_to_obstacle_m(self, x_m, y_m) -> np.ndarray:
        """Clearance at world points (nearest cell, resolution-limited); 0 off the grid."""
        row, col = self.world_to_cell(x_m, y_m)
        ok = self.inside(row, col)
        out = np.zeros(np.shape(row))
        out[ok] = self.clearance_m[row[ok], col[ok]]
        return out

    def traversable(self, radius_m: float = ROBOT_RADIUS_M) -> np.ndarray:
        """``(H, W)`` bool: cells where a disc of ``radius_m`` centred on the cell touches no obstacle."""
        return self.clearance_m >= radius_m

    # ------------------------------------------------------------------------------- distance
    def geodesic_distance_m(self, x_m: float, y_m: float, radius_m: float = ROBOT_RADIUS_M) -> np.ndarray:
        """Shortest-path distance in metres from ``(x_m, y_m)`` to every cell, by Fast Marching.

        The path keeps a disc of ``radius_m`` clear of obstacles (cells with less clearance are
        blocked). Returns an ``(H, W)`` float array, ``inf`` where the cell is blocked or unreachable.

        Raises:
            ValueError: the point is off the grid or too close to an obstacle for the radius.
        """
        row, col = self.world_to_cell(x_m, y_m)
        ok = self.traversable(radius_m)
        if not (self.inside(row, col) and ok[row, col]):
            raise BadValue(
                f"({x_m:.2f}, {y_m:.2f}) m is not traversable for a robot of radius {radius_m} m "
                f"in floor plan {self.name or '<unnamed>'}"
            )
        X, Y = self.cell_centres_m
        euclid = np.hypot(X - x_m, Y - y_m)
        # the zero contour is a 2-cell circle around the exact start: second-order FMM needs that much
        # initial front to stay within 2 % of the Euclidean distance near obstacles
        seed_m = 2 * self.resolution_m
        phi = np.ma.MaskedArray(euclid - seed_m, mask=~ok)
        d = skfmm.distance(phi, dx=self.resolution_m)
        out = np.where(np.ma.getmaskarray(d), np.inf, np.ma.getdata(d) + seed_m)
        inner = ok & (euclid <= seed_m)
        out[inner] = euclid[inner]
        return out

    # ------------------------------------------------------------------------------- polygons
    def obstacle_polygons(self, kind: ObstacleKind = "wall", tolerance_m: float | None = None
                          ) -> list[shapely.Polygon]:
        """Obstacle regions as simplified polygons (with holes) in world metres.

        Boundaries run along cell edges (marching squares on the cell mask cuts diagonal corners by at
        most 0.36 cell) and are then simplified with ``tolerance_m`` (default half a cell), so every
        vertex stays within one cell of the grid boundary. Polygons may touch the grid's outer edge.
        """
        tol = self.resolution_m / 2 if tolerance_m is None else tolerance_m
        m = np.pad(self.mask(kind), 1, mode="edge").astype(float)
        h, w = m.shape
        x = self.origin_m[0] + (np.arange(w) - 1) * self.resolution_m
        y = self.origin_m[1] - (np.arange(h) - 1) * self.resolution_m
        # clamp the padded ring back onto the grid's outer edge so polygons stay within the extent
        x0, x1, y0, y1 = self.extent_m
        x = np.clip(x, x0, x1)
        y = np.clip(y, y0, y1)
        gen = contourpy.contour_generator(x, y, m, fill_type=contourpy.FillType.OuterOffset)
        points, offsets = gen.filled(0.5, 1.5)
        polygons = []
        for pts, off in zip(points, offsets, strict=True):
            rings = [pts[a:b] for a, b in pairwise(off)]
            poly = shapely.Polygon(rings[0], rings[1:]).simplify(tol, preserve_topology=True)
            if not poly.is_empty and poly.area > 0:
                polygons.append(poly)
        return polygons


def classify_obstacles(obstacle: np.ndarray) -> np.ndarray:
    """Split an obstacle mask into ``WALL`` (4-connected to the grid edge) and ``FURNITURE`` (islands).

    Returns an ``(H, W)`` int8 array holding ``CellClass.WALL``/``FURNITURE`` on obstacle cells and
    ``CellClass.NAVIGABLE`` elsewhere.
    """
    labels, _ = ndimage.label(obstacle)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    walls = np.isin(labels, edge[edge > 0])
    out = np.full(obstacle.shape, CellClass.NAVIGABLE, dtype=np.int8)
    out[obstacle & walls] = CellClass.WALL
    out[obstacle & ~walls] = CellClass.FURNITURE
    return out
