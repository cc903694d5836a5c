"""The fewest-actions search behind NPL."""

from __future__ import annotations

import pytest

from piprl.navigation.npl import fewest_actions, npl
from piprl.world import CellClass, FloorPlan, Pose
from tests.conftest import box_room


def test_straight_corridor():
    plan = box_room(201, 61)
    # 7 m to go, success within 0.5 m: 6.5 m of 0.25 m steps
    assert fewest_actions(plan, Pose(1.0, -1.5, 0.0), (8.0, -1.5)) == 26
    assert fewest_actions(plan, Pose(1.0, -1.5, 90.0), (8.0, -1.5)) == 26 + 9  # nine 10° turns first
    assert fewest_actions(plan, Pose(1.0, -1.5, 0.0), (1.2, -1.5)) == 0


def test_detour_around_a_wall_costs_more():
    cells = box_room(121, 121).cells.copy()
    cells[58:62, :95] = CellClass.WALL
    plan = FloorPlan(cells, 0.05, (0.0, 0.0))
    straight = (3.0 - 0.5) / 0.25
    assert fewest_actions(plan, Pose(1.5, -1.5, -90.0), (1.5, -4.5)) > straight + 20


def test_unreachable_and_npl():
    cells = box_room(121, 121).cells.copy()
    cells[58:62, :] = CellClass.WALL
    plan = FloorPlan(cells, 0.05, (0.0, 0.0))
    assert fewest_actions(plan, Pose(1.5, -1.5, 0.0), (1.5, -4.5), max_actions=300) == 300
    assert npl(50, 25) == 2.0 and npl(1000, 40) == 25.0
    with pytest.raises(ValueError, match="not traversable"):
        fewest_actions(plan, Pose(0.05, -0.05, 0.0), (1.5, -1.5))
