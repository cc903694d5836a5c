"""Frontier exploration on a small room: which frontier the explorer is sent to, and when none."""

from __future__ import annotations

import math

import numpy as np

from piprl.experiments.settings import world_settings
from piprl.navigation.exploration import frontier_waypoint
from piprl.navigation.simulator import WinSimulator
from piprl.navigation.tasks import Target, Task
from piprl.world import Action, Pose
from tests.conftest import box_room


def explored_room() -> WinSimulator:
    plan = box_room(61, 41)  # 3 m × 2 m: a full turn in the middle sees all of it
    sim = WinSimulator(Task("Z", plan.name, Pose(1.5, -1.0, 0.0), Target("Z1", 2.5, -1.0, 1, 0.0)),
                       world_settings("quick", mode="fast"), plan=plan)
    sim.reset(np.random.default_rng(0))
    for _ in range(36):
        sim.step(Action.LEFT)
    return sim


def test_a_frontier_is_found_far_enough_away():
    sim = explored_room()
    assert frontier_waypoint(sim) is None  # all seen
    r, c = sim.plan.world_to_cell(0.3, -1.0)  # 1.2 m away
    sim.slam.explored[r, c - 1:c + 2] = False
    x, y = frontier_waypoint(sim)
    assert math.hypot(x - 0.3, y + 1.0) < 0.15


def test_a_frontier_the_robot_stands_at_is_never_chosen():
    # a frontier within reach at once: the Option arrives, the camera may never see the unexplored cell from
    # there, and an explorer sent back to it turned on the spot for 500 actions (V-SLAM on T9)
    sim = explored_room()
    r, c = sim.plan.world_to_cell(1.8, -1.0)  # 0.3 m away
    sim.slam.explored[r, c] = False
    assert frontier_waypoint(sim) is None


def test_a_frontier_the_robot_could_not_get_to_is_skipped():
    sim = explored_room()
    for x in (0.3, 2.7):  # two frontiers, 1.2 m either side of the robot
        r, c = sim.plan.world_to_cell(x, -1.0)
        sim.slam.explored[r, c - 1:c + 2] = False
    first = frontier_waypoint(sim)
    other = frontier_waypoint(sim, avoid=[first])
    assert other is not None and math.hypot(other[0] - first[0], other[1] - first[1]) > 2.0
    assert frontier_waypoint(sim, avoid=[first, other]) is None


def test_the_march_stops_at_the_nearest_frontier_with_the_same_choice(monkeypatch):
    # the explorer marches only as far as the nearest frontier (4 m, 8 m, 16 m, then all of the map), each band
    # on the box round the robot that holds it; on a big map part-explored from many poses it picks exactly what
    # the whole march picks, near and far
    from piprl.navigation import exploration
    from piprl.navigation.tasks import task_by_id

    sim = WinSimulator(task_by_id("U1"), world_settings("quick", mode="fast"))
    sim.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    picks = []
    for _ in range(12):
        a = math.radians(float(rng.uniform(-180, 180)))
        p = sim.pose_estimate
        sim.drive_to((p.x_m + 3 * math.cos(a), p.y_m + 3 * math.sin(a)))
        for min_m in (1.0, 5.0, 12.0):
            banded = frontier_waypoint(sim, min_m, np.random.default_rng(2))
            monkeypatch.setattr(exploration, "_BANDS_M", ())
            whole = frontier_waypoint(sim, min_m, np.random.default_rng(2))
            monkeypatch.undo()
            assert banded == whole
            picks.append(banded)
    assert any(p is not None for p in picks) and len(set(picks)) > 5


def test_a_bands_march_on_its_box_gives_the_whole_maps_distances():
    from piprl.navigation.exploration import _distances
    from piprl.navigation.planner import distance_field
    from piprl.navigation.tasks import task_by_id

    sim = WinSimulator(task_by_id("U1"), world_settings("quick", mode="full"))
    sim.reset(np.random.default_rng(0))
    h, w = sim.plan.shape
    blocked = sim.inflated.soft(0, h, 0, w).copy()  # SLAM's first map: the unexplored counts as free
    rc = tuple(int(v) for v in sim.plan.world_to_cell(sim.pose_estimate.x_m, sim.pose_estimate.y_m))
    whole = distance_field(blocked, rc, sim.plan.resolution_m)
    for band in (4.0, 8.0):
        d = _distances(blocked, rc, sim.plan.resolution_m, band)
        near = whole < band - 0.5
        assert near.sum() > 1000 and np.array_equal(d[near], whole[near])  # bit for bit
        assert not np.isfinite(d[whole > band + 0.5]).any()


def test_frontier_cells_are_looked_for_in_the_explored_box_alone():
    from scipy import ndimage

    from piprl.navigation.exploration import _frontier_cells

    rng = np.random.default_rng(0)
    for trial in range(200):  # boxes at the map's edges and corners, empty maps, maps all explored
        h, w = (int(v) for v in rng.integers(1, 40, size=2))
        explored = np.zeros((h, w), dtype=bool)
        if trial % 4:
            r, c = rng.integers(0, h), rng.integers(0, w)
            explored[r:r + rng.integers(1, 40), c:c + rng.integers(1, 40)] = True
            explored &= rng.random((h, w)) < 0.9
        elif trial % 8 == 4:
            explored[:] = True
        obstacles = rng.random((h, w)) < 0.2
        whole = np.nonzero(explored & ~obstacles & ndimage.binary_dilation(~explored))
        got = _frontier_cells(explored, obstacles)
        assert all(np.array_equal(a, b) for a, b in zip(whole, got, strict=True)), trial


def test_a_pose_estimate_past_the_maps_edge_explores_from_the_nearest_cell():
    # a cropped map's floor runs off the grid, and SLAM's estimate of a robot at the edge can lie beyond it
    from piprl.world import CellClass, FloorPlan

    cells = np.full((40, 120), CellClass.NAVIGABLE, dtype=np.int8)
    cells[:2], cells[-2:] = CellClass.WALL, CellClass.WALL  # a corridor open at both ends
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "open corridor")
    sim = WinSimulator(Task("Z", plan.name, Pose(5.5, -1.0, 0.0), Target("Z1", 1.0, -1.0, 1, 0.0)),
                       world_settings("quick", mode="fast"), plan=plan)
    sim.reset(np.random.default_rng(0))
    sim.slam.explored[:] = True
    sim.slam.explored[18:22, 60] = False  # 3 m west of the edge
    sim.robot.pose = Pose(5.99, -1.0, 180.0)  # rounds to column 120 of 120
    x, y = frontier_waypoint(sim)
    assert math.hypot(x - 3.0, y + 1.0) < 0.1
