"""FloorPlan queries: frame, free space, clearance, geodesic distance, polygons."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from piprl.world import CellClass, FloorPlan, classify_obstacles
from tests.conftest import box_room


def test_frame_round_trip(box):
    r, c = box.world_to_cell(*box.cell_to_world(np.array([3, 10]), np.array([7, 40])))
    assert r.tolist() == [3, 10] and c.tolist() == [7, 40]
    x, y = box.cell_to_world(10, 20)
    assert (x, y) == pytest.approx((1.0, -0.5))
    assert box.extent_m == pytest.approx((-0.025, 4.025, -3.025, 0.025))


def test_free_and_clearance(box):
    assert box.is_free(2.0, -1.5) and not box.is_free(0.0, 0.0) and not box.is_free(99.0, 0.0)
    # the wall occupies columns 0-1 (edge at x = 0.075 m): a point at x = 1.0 m is 0.925 m from it
    assert box.distance_to_obstacle_m(1.0, -1.5) == pytest.approx(0.925, abs=0.01)
    assert box.distance_to_obstacle_m(0.0, 0.0) == 0.0


def test_rejects_bad_grids():
    with pytest.raises(ValueError, match="unknown cell value 7"):
        FloorPlan(np.array([[1, 7]]))
    with pytest.raises(ValueError, match="resolution_m must be > 0"):
        FloorPlan(np.ones((3, 3), dtype=np.int8), resolution_m=0.0)
    with pytest.raises(ValueError, match="non-empty 2-D"):
        FloorPlan(np.ones(3, dtype=np.int8))


def test_geodesic_equals_euclidean_in_empty_room(box):
    d = box.geodesic_distance_m(0.6, -0.6)
    X, Y = box.cell_centres_m
    euclid = np.hypot(X - 0.6, Y - 0.6 * -1)
    far = np.isfinite(d) & (euclid > 0.5)
    rel = np.abs(d[far] - euclid[far]) / euclid[far]
    assert rel.max() < 0.02
    assert np.isinf(d[0, 0])  # inside the wall


def test_geodesic_exceeds_euclidean_around_wall():
    plan = box_room()
    cells = plan.cells.copy()
    cells[:45, 40:42] = CellClass.WALL  # a partition from the top wall, leaving a gap at the bottom
    plan = FloorPlan(cells, 0.05, (0.0, 0.0))
    d = plan.geodesic_distance_m(1.0, -0.5)
    r, c = plan.world_to_cell(3.0, -0.5)
    straight = 2.0
    assert d[r, c] > straight * 1.5
    # the path goes down past the partition's end (row 45, 2.25 m) with the robot's radius as margin
    down_and_back = 2 * np.hypot(1.0, 2.25 + 0.1 - 0.5)
    assert d[r, c] == pytest.approx(down_and_back, rel=0.05)


def test_geodesic_refuses_blocked_start(box):
    with pytest.raises(ValueError, match="not traversable"):
        box.geodesic_distance_m(0.05, -1.0)


def test_polygons_follow_the_grid(box):
    walls = box.obstacle_polygons("wall")
    assert len(walls) == 1 and len(walls[0].interiors) == 1
    hole = shapely.Polygon(walls[0].interiors[0])
    # free cells span columns 2-78, rows 2-58: edges at x 0.075..3.925, y -0.075..-2.925
    assert hole.bounds == pytest.approx((0.075, -2.925, 3.925, -0.075), abs=0.05)
    assert box.obstacle_polygons("furniture") == []


def test_walls_and_furniture_are_told_apart():
    obstacle = np.zeros((20, 20), dtype=bool)
    obstacle[0, :] = True  # touches the edge: wall
    obstacle[8:11, 8:11] = True  # island: furniture
    kinds = classify_obstacles(obstacle)
    assert kinds[0, 5] == CellClass.WALL and kinds[9, 9] == CellClass.FURNITURE
    assert kinds[5, 5] == CellClass.NAVIGABLE


def test_polygons_within_a_cell_of_bowlus_grid(bowlus):
    polys = bowlus.obstacle_polygons("obstacle")
    boundary = shapely.union_all([p.boundary for p in polys])
    # every obstacle cell centre next to free space lies within 5 cm of a polygon boundary
    from scipy import ndimage

    edge = bowlus.mask("obstacle") & ndimage.binary_dilation(bowlus.free)
    X, Y = bowlus.cell_centres_m
    pts = shapely.points(X[edge], Y[edge])
    assert shapely.distance(pts, boundary).max() <= 0.05 + 1e-9
