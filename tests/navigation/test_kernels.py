"""The Option's compiled loops answer bit for bit what the NumPy and plain-Python code they replaced answered."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from piprl.navigation.inflation import InflatedMap, disc_offsets
from piprl.navigation.kernels import (
    cells_in_view,
    clear_run_m,
    first_stop,
    forward_poses,
    reaches,
    steepest_descent,
    steps_clear,
)
from piprl.navigation.planner import distance_field
from piprl.world import load_bundled
from piprl.world.robot import wrap_deg


@pytest.fixture(scope="module")
def plan():
    return load_bundled("Hometown")


@pytest.fixture(scope="module")
def soft(plan):
    h, w = plan.shape
    return InflatedMap(~plan.free, 0.10, plan.resolution_m).soft(0, h, 0, w).copy()


def free_points(plan, rng, n):
    rows, cols = np.nonzero(plan.traversable(0.10))
    i = rng.integers(len(rows), size=n)
    x, y = plan.cell_to_world(rows[i], cols[i])
    return x + rng.uniform(-0.025, 0.025, n), y + rng.uniform(-0.025, 0.025, n)


def window_lookup(grid, window, r, c):
    r0, r1, c0, c1 = window
    inside = (r >= r0) & (r < r1) & (c >= c0) & (c < c1)
    return grid[r0:r1, c0:c1].ravel()[np.where(inside, (r - r0) * (c1 - c0) + (c - c0), 0)], inside


def test_cells_in_view_as_the_vectorised_test(plan, soft):
    rng = np.random.default_rng(0)
    xs, ys = free_points(plan, rng, 60)
    (ox, oy), res = plan.origin_m, plan.resolution_m
    outcomes = set()
    for x, y in zip(xs, ys, strict=True):
        here = plan.cell_of(x, y, clip=True)
        window = (max(0, here[0] - 60), min(plan.shape[0], here[0] + 61), max(0, here[1] - 60),
                  min(plan.shape[1], here[1] + 61))
        cells = np.c_[rng.integers(window[0], window[1], 40), rng.integers(window[2], window[3], 40)]
        gx, gy = plan.cell_to_world(cells[:, 0], cells[:, 1])
        n = max(2, math.ceil(2 * float(np.max(np.hypot(gx - x, gy - y))) / res))
        t = (np.arange(n) + 1)[None, :] / n
        sr, sc = plan.world_to_cell(x + t * (gx[:, None] - x), y + t * (gy[:, None] - y))
        hit, inside = window_lookup(soft, window, sr, sc)
        expected = ~((hit | ~inside) & ((sr != here[0]) | (sc != here[1]))).any(axis=1)
        got = cells_in_view(soft[window[0]:window[1], window[2]:window[3]], window[0], window[2], ox, oy, res, x, y,
                            *here, cells)
        assert np.array_equal(got, expected)
        outcomes |= set(expected.tolist())
    assert outcomes == {True, False}


def test_steps_clear_and_clear_run_as_the_vectorised_tests(plan, soft):
    rng = np.random.default_rng(1)
    (ox, oy), res = plan.origin_m, plan.resolution_m
    h, w = plan.shape
    headings = rng.uniform(-180, 180, 36)
    outcomes = set()
    for x, y in zip(*free_points(plan, rng, 80), strict=True):
        th = np.radians(headings)[:, None]
        t = np.arange(1, 26) / 25
        r, c = plan.world_to_cell(x + t * (np.cos(th) * 0.25), y + t * (np.sin(th) * 0.25))
        here = plan.world_to_cell(x, y)
        expected = ~((soft[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)] & ((r != here[0]) | (c != here[1])))
                     | ~plan.inside(r, c)).any(axis=1)
        assert np.array_equal(steps_clear(soft, 0, 0, ox, oy, res, x, y, headings, 0.25, 25), expected)
        outcomes |= set(expected.tolist())
        a = math.radians(headings[0])
        steps = np.arange(1, 201) * res
        rr, cc = plan.world_to_cell(x + steps * math.cos(a), y + steps * math.sin(a))
        hit = np.flatnonzero(~plan.inside(rr, cc) | soft[np.clip(rr, 0, h - 1), np.clip(cc, 0, w - 1)])
        want = float(steps[hit[0] - 1]) if len(hit) and hit[0] > 0 else (0.0 if len(hit) else 10.0)
        assert clear_run_m(soft, np.zeros((1, 2), dtype=np.int64), ox, oy, res, x, y, math.cos(a), math.sin(a),
                           200, 10.0) == want
        # the obstacles themselves with the robot's disc: the same as the inflated map, cell for cell
        assert clear_run_m(~plan.free, disc_offsets(0.10, res), ox, oy, res, x, y, math.cos(a), math.sin(a),
                           200, 10.0) == want
    assert outcomes == {True, False}


def reference_descent(d: np.ndarray, r: int, c: int, max_cells: int) -> list[tuple[int, int]]:
    out = []
    for _ in range(max_cells):
        best, nxt = d[r, c], None
        for rr in (r - 1, r, r + 1):
            for cc in (c - 1, c, c + 1):
                inside = 0 <= rr < d.shape[0] and 0 <= cc < d.shape[1]
                if inside and (rr, cc) != (r, c) and d[rr, cc] < best:
                    best, nxt = d[rr, cc], (rr, cc)
        if nxt is None:
            break
        out.append(nxt)
        r, c = nxt
    return out


def test_steepest_descent_as_the_python_walk(plan):
    blocked = ~plan.traversable(0.10)
    goal = (int(np.argwhere(~blocked)[0][0]), int(np.argwhere(~blocked)[0][1]))
    d = distance_field(blocked, goal, plan.resolution_m)
    rng = np.random.default_rng(2)
    starts = np.argwhere(np.isfinite(d))[rng.integers(np.isfinite(d).sum(), size=30)]
    for r, c in starts:
        got = steepest_descent(d, int(r), int(c), 400)
        assert [tuple(p) for p in got.tolist()] == reference_descent(d, int(r), int(c), 400)
    assert len(steepest_descent(d, *goal, 400)) == 0


def split(plan) -> np.ndarray:
    """The traversable cells, with a wall down the middle of the map: two sides the front cannot cross."""
    free = plan.traversable(0.10)
    free[:, plan.shape[1] // 2 - 2:plan.shape[1] // 2 + 2] = False
    return free


def test_reaches_as_labelling(plan):
    free = split(plan)
    labels, _ = ndimage.label(free)
    rng = np.random.default_rng(3)
    cells = np.argwhere(free)[rng.integers(free.sum(), size=(40, 3))]
    answers = set()
    for a, b, c in cells:
        goal = np.zeros(plan.shape, dtype=bool)
        goal[tuple(b)] = goal[tuple(c)] = True
        expected = bool(labels[tuple(a)] in (labels[tuple(b)], labels[tuple(c)]))
        assert reaches(free, *map(int, a), goal) == expected
        answers.add(expected)
    assert answers == {True, False}
    assert not reaches(free, 0, 0, free)  # a blocked corner reaches nothing


def test_a_window_the_front_cannot_cross_is_not_marched(plan):
    blocked = ~split(plan)
    rng = np.random.default_rng(5)
    cells = np.argwhere(~blocked)[rng.integers((~blocked).sum(), size=(30, 2))]
    skipped = 0
    for goal, robot in cells:
        marched = distance_field(blocked, tuple(goal), plan.resolution_m)
        d = distance_field(blocked, tuple(goal), plan.resolution_m, must_reach=tuple(robot))
        if d is None:
            skipped += 1
            assert not np.isfinite(marched[tuple(robot)])
        else:
            assert np.array_equal(d, marched) and np.isfinite(d[tuple(robot)])
    assert 0 < skipped < len(cells)


def test_forward_poses_as_the_controllers_arithmetic():
    x, y, h = 1.23, -4.56, 170.0
    got = forward_poses(x, y, h, 0.25, 40)
    for i in range(40):
        th = math.radians(h)
        x, y, h = x + math.cos(th) * 0.25, y + math.sin(th) * 0.25, wrap_deg(h)
        assert tuple(got[i]) == (x, y, h)


def reference_first_stop(plan, poses, m, window, distance, soft, aim, k=5):
    """The controller's old per-pose tests: on the field, in view of the aim, the next step clear."""
    r0, r1, c0, c1 = window
    h, w = plan.shape
    res = plan.resolution_m
    for i in range(m):
        x, y, hd = poses[i]
        r, c = plan.cell_of(x, y)
        on = (r0 <= r < r1 and c0 <= c < c1 and (r0 == 0 or r - k >= r0) and (r1 == h or r + k < r1)
              and (c0 == 0 or c - k >= c0) and (c1 == w or c + k < c1))
        if not on or not np.isfinite(distance[r - r0, c - c0]):
            return i
        n = max(2, math.ceil(2 * math.hypot(aim[0] - x, aim[1] - y) / res))
        t = (np.arange(n) + 1) / n
        sr, sc = plan.world_to_cell(x + t * (aim[0] - x), y + t * (aim[1] - y))
        hit, inside = window_lookup(soft, window, sr, sc)
        if ((hit | ~inside) & ((sr != r) | (sc != c))).any():
            return i
        th = np.radians(hd)
        t = np.arange(1, 26) / 25
        sr, sc = plan.world_to_cell(x + t * (np.cos(th) * 0.25), y + t * (np.sin(th) * 0.25))
        hit, inside = window_lookup(soft, window, sr, sc)
        if ((hit & ((sr != r) | (sc != c))) | ~inside).any():
            return i
    return m


def test_first_stop_as_the_per_pose_tests(plan, soft):
    (ox, oy), res = plan.origin_m, plan.resolution_m
    h, w = plan.shape
    blocked = ~plan.traversable(0.10)
    rng = np.random.default_rng(4)
    gx, gy = free_points(plan, rng, 1)
    goal = plan.cell_of(float(gx[0]), float(gy[0]))
    distance = distance_field(blocked, goal, res)
    stops = set()
    for i, (x, y) in enumerate(zip(*free_points(plan, rng, 60), strict=True)):
        heading = float(rng.uniform(-180, 180))
        poses = forward_poses(x, y, heading, 0.25, 40)
        a = math.radians(heading)
        aim = (ox + plan.cell_of(x + 1.5 * math.cos(a), y + 1.5 * math.sin(a))[1] * res,
               oy - plan.cell_of(x + 1.5 * math.cos(a), y + 1.5 * math.sin(a))[0] * res)
        window = (0, h, 0, w) if i % 2 else (max(0, goal[0] - 80), min(h, goal[0] + 81), 0, w)
        r0, r1, c0, c1 = window
        got = first_stop(poses, 40, window, (h, w), 5, distance[r0:r1, c0:c1], soft[r0:r1, c0:c1],
                         soft[r0:r1, c0:c1], *aim, 0.25, 25, ox, oy, res)
        assert got == reference_first_stop(plan, poses.tolist(), 40, window, distance[r0:r1, c0:c1], soft, aim)
        stops.add(got)
    assert len(stops) > 3  # runs of many lengths, the per-pose tests each ending some
