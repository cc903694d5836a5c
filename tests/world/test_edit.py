"""Editing SLAM maps: crop, close dotted walls, drop speckle and laser streaks, and the warnings."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.world import CellClass, FloorPlan, load_ros_map, save_ros_map
from piprl.world.edit import close_gaps, crop, drop_narrow_floor, drop_specks, inspect, reclassify
from tests.conftest import box_room

W, F, N, U = CellClass.WALL, CellClass.FURNITURE, CellClass.NAVIGABLE, CellClass.UNKNOWN


def slam_room() -> FloorPlan:
    """A 3 m × 2 m room inside unmapped space, its left wall dotted (one cell in two), a speck inside, and a
    one-cell laser streak leaving through the right wall into the unknown."""
    cells = np.full((60, 100), U, dtype=np.int8)
    cells[10:50, 20:80] = W
    cells[12:48, 22:78] = N
    cells[12:48:2, 20:22] = N  # the dotted left wall
    cells[30, 50] = F  # a speck
    cells[30, 78:95] = N  # a streak through the right wall
    return FloorPlan(cells, 0.05, (0.0, 0.0), "slam-room")


def test_walls_reaching_the_unknown_are_walls():
    plan = slam_room()
    # a wall that touches unmapped space is a wall, not furniture, though it never reaches the grid's edge
    assert plan.cells[10, 40] == W and reclassify(plan.cells)[10, 40] == W
    isolated = np.full((20, 20), N, dtype=np.int8)
    isolated[8:10, 8:10] = W
    assert (reclassify(isolated)[8:10, 8:10] == F).all()


def test_ros_maps_count_unmapped_space_as_outside(tmp_path):
    plan = slam_room()
    cells = plan.cells.copy()
    cells[cells == F] = W
    back = load_ros_map(save_ros_map(FloorPlan(cells, 0.05, (0.0, 0.0), "r"), tmp_path / "r.yaml"))
    assert back.cells[10, 40] == W and back.cells[30, 50] == F and back.cells[0, 0] == U


def test_crop_keeps_the_frame_and_refuses_an_empty_box():
    plan = box_room(81, 61)
    part = crop(plan, 1.0, -2.0, 2.0, -1.0)
    assert part.shape == (21, 21) and part.origin_m == pytest.approx((1.0, -1.0))
    assert part.cells[10, 10] == plan.cells[30, 30]
    assert crop(plan, 2.0, -1.0, 1.0, -2.0).shape == (21, 21)  # corners in any order
    with pytest.raises(ValueError, match="holds no cell"):
        crop(plan, 10, 10, 11, 11)


def test_close_gaps_makes_a_dotted_wall_solid_and_specks_go():
    plan = slam_room()
    assert any("obstacle islands" in w for w in inspect(plan)) is False  # one speck is no speckle
    closed = close_gaps(plan, 0.1)
    assert (closed.cells[12:48, 20:22] == W).all()
    assert closed.cells[30, 50] == F and drop_specks(closed, 0.01).cells[30, 50] == N
    assert (closed.free == plan.free)[25:35, 30:70].all()  # the room's floor is untouched


def test_narrow_floor_becomes_unknown_and_leaks_are_reported():
    plan = slam_room()
    wide = drop_narrow_floor(plan, 0.3)
    assert (wide.cells[30, 80:95] == U).all() and wide.cells[30, 60] == N
    open_box = FloorPlan(np.full((20, 20), N, dtype=np.int8), 0.05, (0.0, 0.0), "open")
    warnings = inspect(open_box)
    assert any("no walls" in w for w in warnings) and any("reaches the grid's edge in 76 cells" in w for w in warnings)
    assert inspect(box_room()) == []
