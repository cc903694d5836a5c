"""Frontier exploration on a small room: which frontier the explorer is sent to, and when none."""

from __future__ import annotations

import math

import numpy as np

from piprl.navigation.exploration import frontier_waypoint
from piprl.navigation.simulator import SimConfig, WinSimulator
from piprl.navigation.tasks import Target, Task
from piprl.world import Action, Pose
from tests.conftest import box_room


def explored_room() -> WinSimulator:
    plan = box_room(61, 41)  # 3 m × 2 m: a full turn in the middle sees all of it
    sim = WinSimulator(Task("Z", plan.name, Pose(1.5, -1.0, 0.0), Target("Z1", 2.5, -1.0, 1, 0.0)),
                       SimConfig(mode="fast"), plan=plan)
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
    # the explorer marches only as far as the nearest frontier (4 m, then 16 m, then all of the map); on a big
    # map part-explored from many poses it picks exactly what the whole march picks, near and far
    from piprl.navigation import exploration
    from piprl.navigation.tasks import task_by_id

    sim = WinSimulator(task_by_id("U1"), SimConfig(mode="fast"))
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
