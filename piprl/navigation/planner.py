"""The waypoint Option's planner: Fast Marching on the inflated map, an aim along the way that the robot can
drive to in a straight line, and a local controller that turns the short way and never drives into what it
knows."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import skfmm

from piprl.checks import Range, check_ranges, positive, whole
from piprl.errors import BadValue
from piprl.navigation.inflation import InflatedMap, box_round, inflated_at
from piprl.navigation.kernels import (
    cells_in_view,
    first_stop,
    forward_poses,
    reaches,
    steepest_descent,
    steps_clear,
)
from piprl.world.floorplan import ROBOT_RADIUS_M, FloorPlan
from piprl.world.robot import HEADINGS, TURN_DEG, Action, Pose, wrap_deg


@dataclass(frozen=True)
class PlannerConfig:
    """Planning and control settings (after ANS's planner and deterministic local policy).

    Attributes:
        radius_m: obstacles are inflated by the robot radius, with the robot's own collision test.
        stg_cells: the robot's own cells and the first steps of the way are planned within this many cells.
        lookahead_cells: the controller aims at most this far along the way (400 = 20 m).
        aim_slack_m: ways through different aims within this much of the shortest count as equally short.
        turn_threshold_deg: the controller turns when its aim is more than this far off (or more than
            ``lateral_tolerance_m`` beside the aim after driving there straight, whichever is looser).
        lateral_tolerance_m: see ``turn_threshold_deg``.
        blocked_move_m: a forward step shorter than this counts as blocked and marks what it hit.
        margin_m: Fast Marching runs on the box around robot and goal grown by this much; the box grows when the
            way between them leaves it.
        window_growth: each time the way leaves the box, its margin grows by this factor. In full mode most of
            Fast Marching's time goes into the boxes grown after newly seen obstacles closed the way in the first
            one: 1.5 makes full mode about 1.2× faster, but the known-target oracle took 2.4 % more actions on the
            training maps (docs/navigation.md), so the default stays 3.
        forward_m: the nominal forward step, for the controller's collision check.
        squeeze_m, squeeze_speed: on a map that may be wrong (SLAM), cells closer to an obstacle than the
            robot radius but not closer than ``radius_m - squeeze_m`` are passable at this fraction of the
            speed: a doorway that mapping noise narrowed stays a way through, though a costly one. A map known
            to be exact (fast mode) sets ``squeeze_m`` to 0.
        berth_m: on a map that may be wrong (SLAM), cells within this much beyond the robot radius of an obstacle
            are passable at ``squeeze_speed`` too, and straight aims keep this far clear: a pose estimate a few
            cm off grazes what a way along an obstacle's edge passes, and every graze costs turns. Fast mode
            (the exact map and pose) plans without it.
        unknown_speed: on SLAM's map, a cell no depth ray has reached yet is passable at this fraction of the
            speed. 1 is ANS's planner (the unexplored is free); below 1 a way through what the robot has seen
            beats an equally long guess through what it has not. Cells explored while a field is in use count
            as explored from its next replanning on.
        unknown_free_m: with ``unknown_speed`` below 1, the unexplored within this distance of the robot still
            counts as free: the robot sees it within a turn or two.
        replan_on_berth: a field in use is planned again when a cell on the way ahead comes within the berth of a
            newly seen obstacle (True), or only when one comes within the robot radius itself (False): the way
            then stays a way the robot fits through, though with less than the berth to spare.
        turn_commit_deg: a turn in place under way keeps its direction unless the other way reaches a heading as
            good (a clear step, a miss of the aim within 10° of the chosen heading's) by more than this many degrees
            less turning. Noisy turns shift the robot and its aim a little, so an aim about behind the robot
            flips from side to side; deciding afresh at every turn then turns left and right in place. 0 decides
            afresh at every turn (as ANS's controller does).
    """

    radius_m: float = ROBOT_RADIUS_M
    stg_cells: int = 5
    lookahead_cells: int = 400
    aim_slack_m: float = 0.1
    turn_threshold_deg: float = 10.0
    lateral_tolerance_m: float = 0.05
    blocked_move_m: float = 0.20
    margin_m: float = 1.0
    window_growth: float = 3.0
    forward_m: float = 0.25
    squeeze_m: float = 0.05
    squeeze_speed: float = 0.2
    berth_m: float = 0.05
    unknown_speed: float = 1.0
    unknown_free_m: float = 0.0
    turn_commit_deg: float = 45.0
    replan_on_berth: bool = True

    RANGES: ClassVar[dict[str, Range]] = {
        "radius_m": positive(2), "stg_cells": whole(1, 100), "lookahead_cells": whole(1, 10_000),
        "aim_slack_m": Range(0, 10), "turn_threshold_deg": Range(0, 180), "lateral_tolerance_m": Range(0, 10),
        "blocked_move_m": Range(0, 10), "margin_m": Range(0, 1000),
        "window_growth": Range(1, 100, low_open=True),  # 1 would never grow the box: an endless loop
        "forward_m": positive(5), "squeeze_m": Range(0, 2), "squeeze_speed": positive(1), "berth_m": Range(0, 2),
        "unknown_speed": positive(1), "unknown_free_m": Range(0, 100), "turn_commit_deg": Range(0, 360)}

    def __post_init__(self):
        check_ranges(self, self.RANGES)
        if self.squeeze_m > self.radius_m:
            raise BadValue(f"PlannerConfig.squeeze_m: must be at most radius_m = {self.radius_m}, got {self.squeeze_m}")


def distance_field(blocked: np.ndarray, goal_rc: tuple[int, int], resolution_m: float,
                   goal_region: np.ndarray | None = None, speed: np.ndarray | None = None,
                   must_reach: tuple[int, int] | None = None, narrow_m: float | None = None) -> np.ndarray | None:
    """``(H, W)`` Fast-Marching distance in metres over unblocked cells to ``goal_rc`` (or to the cells of the
    ``(H, W)`` bool ``goal_region``, which then read 0); ``inf`` where the goal cannot be reached. With an
    ``(H, W)`` ``speed`` (1 = free), a metre through a cell of speed ``s`` counts ``1 / s`` metres. With
    ``must_reach``, None without marching when the front cannot reach that cell. With ``narrow_m``, the march
    stops there: cells farther read ``inf`` too, the others exactly what the whole march gives them."""
    blocked = blocked.copy()
    r, c = goal_rc
    blocked[max(0, r - 1):r + 2, max(0, c - 1):c + 2] = False  # the front needs room to start from
    goal = np.zeros(blocked.shape, dtype=bool)
    goal[goal_rc] = True
    if goal_region is not None:
        goal |= goal_region & ~blocked
    if must_reach is not None and not reaches(~blocked, *must_reach, goal):
        return None
    phi = np.ma.MaskedArray(np.where(goal, -1.0, 1.0), blocked)
    narrow = {} if narrow_m is None else {"narrow": narrow_m}
    d = (skfmm.distance(phi, dx=resolution_m, **narrow) if speed is None
         else skfmm.travel_time(phi, speed, dx=resolution_m, **narrow))
    out = np.where(np.ma.getmaskarray(d), np.inf, np.ma.getdata(d) + resolution_m / 2)
    out[goal] = 0.0
    return out


@dataclass
class _Field:
    """A distance field on a window ``rows × cols`` of the map, and the inflated map it was planned on."""

    goal_rc: tuple[int, int]
    window: tuple[int, int, int, int]  # r0, r1, c0, c1
    hard: np.ndarray  # cells the robot believes it would hit (inflated by radius - squeeze), visited cells open
    soft: np.ndarray  # cells within the full robot radius (and the berth) of an obstacle, visited cells open
    blocked: np.ndarray  # ``hard`` with the robot's own cells opened too: what Fast Marching runs on
    distance: np.ndarray  # (r1 - r0, c1 - c0) metres to the goal region
    goal_cells: np.ndarray  # (G, 2) window cells of the goal region
    version: int  # the inflated map's version it was planned on

    def contains(self, rc: tuple[int, int]) -> bool:
        r0, r1, c0, c1 = self.window
        return r0 <= rc[0] < r1 and c0 <= rc[1] < c1

    def descend(self, r: int, c: int, max_cells: int) -> np.ndarray:
        """``(K, 2)`` window cells of the steepest way down from ``(r, c)`` towards the goal, at most
        ``max_cells`` of them (:func:`~piprl.navigation.kernels.steepest_descent`)."""
        return steepest_descent(self.distance, r, c, max_cells)


class Planner:
    """Plans towards one goal at a time on an :class:`InflatedMap` that may change between calls.

    The robot's own 3 × 3 cells and every cell it has stood on are never blocked (ANS), so a collision mark or
    a noisy map cannot wall the robot in. The distance field is recomputed only when the goal changes, the way
    ahead of the robot changes or the robot leaves the window; the window grows only when the way from robot
    to goal leaves it while the whole map still connects them (a check, not a hopeless whole-map search).
    """

    def __init__(self, plan: FloorPlan, inflated: InflatedMap, config: PlannerConfig = PlannerConfig(),
                 explored: np.ndarray | None = None):
        self.plan, self.inflated, self.config = plan, inflated, config
        # (H, W) bool, SLAM's explored cells, updated in place as the robot sees more (None: all known)
        self.explored = explored if config.unknown_speed != 1.0 else None
        self.res = float(plan.resolution_m)
        self.visited = np.zeros(plan.shape, dtype=bool)
        self._field: _Field | None = None
        self._aim: tuple[tuple[int, int], tuple[int, int]] | None = None  # (goal cell, aim cell)
        # the turn in place under way: (goal cell, x_m and y_m where it began, +1 left / -1 right)
        self._turn: tuple[tuple[int, int], float, float, int] | None = None
        # the robot checks its forward move every 1 cm, at the fractions (i + 1) / n, i < n (Robot.step)
        self._forward_samples = max(1, math.ceil(config.forward_m / 0.01))
        self._turns = np.arange(1 - HEADINGS // 2, HEADINGS // 2 + 1)  # every heading, as turns (left positive)

    # ---------------------------------------------------------------------------------- map
    def cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """The cell of one world point (:meth:`FloorPlan.cell_of`)."""
        return self.plan.cell_of(x_m, y_m)

    def grid_cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """:meth:`cell`, moved onto the grid: a pose estimate can drift past the edge of a map whose floor runs
        off it (a cropped SLAM map), and the planner plans from the nearest cell it has."""
        return self.plan.cell_of(x_m, y_m, clip=True)

    def visit(self, x_m: float, y_m: float) -> None:
        """Record that the robot stood here; its cell stays traversable for the rest of the episode."""
        r, c = self.plan.cell_of(x_m, y_m)
        h, w = self.visited.shape
        if 0 <= r < h and 0 <= c < w:
            self.visited[r, c] = True

    def _blocked(self, window: tuple[int, int, int, int], robot_rc: tuple[int, int]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A window's ``hard`` and ``soft`` inflation with visited cells opened, and ``hard`` with the robot's own
        cells opened too (what Fast Marching runs on)."""
        r0, r1, c0, c1 = window
        visited = self.visited[r0:r1, c0:c1]
        hard = self.inflated.hard(r0, r1, c0, c1) & ~visited
        soft = self.inflated.soft(r0, r1, c0, c1) & ~visited
        blocked = hard.copy()
        rr, rc = robot_rc[0] - r0, robot_rc[1] - c0
        blocked[max(0, rr - 1):rr + 2, max(0, rc - 1):rc + 2] = False
        return hard, soft, blocked

    def goal_cell(self, goal_xy: tuple[float, float]) -> tuple[int, int]:
        """The goal's cell, or the nearest cell the robot could stand on when the goal is blocked or off the map."""
        h, w = self.plan.shape
        gr, gc = self.cell(*goal_xy)
        return self.inflated.nearest_free(min(max(gr, 0), h - 1), min(max(gc, 0), w - 1))

    def goal_blocked(self, goal_rc: tuple[int, int]) -> bool:
        """Whether the goal cell has become blocked (a map that changes may close it)."""
        r, c = goal_rc
        return bool(self.inflated.hard(r, r + 1, c, c + 1)[0, 0] and not self.visited[r, c])

    # -------------------------------------------------------------------------------- field
    def forget(self) -> None:
        """Drop the distance field: the next call plans afresh (one field per waypoint)."""
        self._field = self._aim = self._turn = None

    def field(self, goal_rc: tuple[int, int], robot_rc: tuple[int, int], goal_radius_m: float = 0.0
              ) -> _Field | None:
        """The distance field to the cells within ``goal_radius_m`` of ``goal_rc`` that reaches the robot, or
        None when no way exists."""
        f = self._field
        if f is not None and f.goal_rc == goal_rc and self._reaches(f, robot_rc):
            if f.version == self.inflated.version:
                return f
            r0, r1, c0, c1 = f.window
            hard, soft, _ = self._blocked(f.window, robot_rc)
            # distances along the way ahead stay right while nothing on it changed: obstacles that appear
            # elsewhere only lengthen other ways (a cleared obstacle's shortcut waits for the next field)
            way = f.descend(robot_rc[0] - r0, robot_rc[1] - c0, self.config.lookahead_cells)
            if not self._way_changed(f, hard, soft, np.vstack([way, (robot_rc[0] - r0, robot_rc[1] - c0)])):
                f.hard, f.soft, f.version = hard, soft, self.inflated.version
                return f
        margin = max(1, round(self.config.margin_m / self.res))
        while True:
            window = box_round(goal_rc, robot_rc, margin, self.plan.shape)
            r0, r1, c0, c1 = window
            hard, soft, blocked = self._blocked(window, robot_rc)
            g = (goal_rc[0] - r0, goal_rc[1] - c0)
            yy, xx = np.ogrid[r0 - goal_rc[0]:r1 - goal_rc[0], c0 - goal_rc[1]:c1 - goal_rc[1]]
            region = ((yy**2 + xx**2) * self.res**2 <= goal_radius_m**2) & ~blocked
            region[g] = True
            band = soft & ~hard
            speed = np.where(band, self.config.squeeze_speed, 1.0) if band.any() else None
            if self.explored is not None:
                free = self.explored[r0:r1, c0:c1]
                if self.config.unknown_free_m > 0:
                    ry, rx = np.ogrid[r0 - robot_rc[0]:r1 - robot_rc[0], c0 - robot_rc[1]:c1 - robot_rc[1]]
                    free = free | ((ry**2 + rx**2) * self.res**2 <= self.config.unknown_free_m**2)
                unknown = np.where(free, 1.0, self.config.unknown_speed)
                speed = unknown if speed is None else speed * unknown
            # a window the way leaves is found by a flood fill, not by marching all of it for nothing
            distance = distance_field(blocked, g, self.res, region, speed, (robot_rc[0] - r0, robot_rc[1] - c0))
            f = None if distance is None else _Field(goal_rc, window, hard, soft, blocked, distance,
                                                     np.argwhere(region), self.inflated.version)
            if f is not None and self._reaches(f, robot_rc):
                self._field = f
                return f
            whole = window == (0, self.plan.shape[0], 0, self.plan.shape[1])
            if whole or not self._connected(goal_rc, robot_rc):
                self._field = None
                return None
            margin = math.ceil(margin * self.config.window_growth)  # the way leaves the window: grow it

    def _way_changed(self, f: _Field, hard: np.ndarray, soft: np.ndarray, cells: np.ndarray) -> bool:
        """Whether the map changed at any of the ``(K, 2)`` window ``cells`` (the way ahead and the robot's cell)
        since ``f`` was planned, given the window's ``hard`` and ``soft`` inflation now. Without
        ``replan_on_berth``, a cell that only came within the berth, not within the robot radius, of an obstacle
        does not count."""
        rows, cols = cells[:, 0], cells[:, 1]
        if (hard[rows, cols] != f.hard[rows, cols]).any():
            return True
        soft_changed = soft[rows, cols] != f.soft[rows, cols]
        if not soft_changed.any():
            return False
        if self.config.replan_on_berth:
            return True
        near = cells[soft_changed & soft[rows, cols]]  # newly within radius + berth: within the radius itself too?
        r0, _r1, c0, _c1 = f.window
        return bool(inflated_at(self.inflated.obstacle, near[:, 0] + r0, near[:, 1] + c0, self.config.radius_m,
                                self.res).any())

    def _reaches(self, f: _Field, rc: tuple[int, int]) -> bool:
        r0, r1, c0, c1 = f.window
        k = self.config.stg_cells
        h, w = self.plan.shape
        inside = (r0 <= rc[0] < r1 and c0 <= rc[1] < c1
                  and (r0 == 0 or rc[0] - k >= r0) and (r1 == h or rc[0] + k < r1)
                  and (c0 == 0 or rc[1] - k >= c0) and (c1 == w or rc[1] + k < c1))
        return inside and bool(np.isfinite(f.distance[rc[0] - r0, rc[1] - c0]))

    def _connected(self, a: tuple[int, int], b: tuple[int, int]) -> bool:
        """Whether any way joins two cells on the whole inflated map."""
        h, w = self.plan.shape
        _, _, blocked = self._blocked((0, h, 0, w), a)
        blocked[max(0, b[0] - 1):b[0] + 2, max(0, b[1] - 1):b[1] + 2] = False
        goal = np.zeros((h, w), dtype=bool)
        goal[b] = True
        return reaches(~blocked, a[0], a[1], goal)

    # ------------------------------------------------------------------------------ control
    def short_term_goal(self, f: _Field, pose: Pose) -> tuple[int, int] | None:
        """Where the controller aims: the farthest cell, reachable in a straight line on the inflated map, through
        which the way to the goal (the straight drive, then the distance field from there) is as short as
        through any other, within ``aim_slack_m``; candidates are the cells of the steepest way down the field
        and of the goal region. None when no neighbouring cell is closer to the goal.

        On a taut way this is its farthest cell in view: the robot drives straight to the corner of the way,
        turns there and drives on. The aim is kept while it stays in view and more than a step away (ANS aims
        at the best cell within 5 cells instead, whose bearing swings after every step).
        """
        r0, _r1, c0, _c1 = f.window
        x_m, y_m = pose.x_m, pose.y_m
        rr, cc = self.grid_cell(x_m, y_m)
        aim = self._aim
        if aim is not None and aim[0] == f.goal_rc and f.contains(aim[1]):
            ax, ay = self._centre(*aim[1])
            far = math.hypot(ax - x_m, ay - y_m) > self.config.forward_m
            if far and self._visible(f, x_m, y_m, np.array([aim[1]]))[0]:
                return aim[1]
        way = f.descend(rr - r0, cc - c0, self.config.lookahead_cells)
        if len(way) == 0:
            return None
        cand = np.add(np.concatenate((way[::2], way[-1:], f.goal_cells[::2])), (r0, c0))
        visible = self._visible(f, x_m, y_m, cand)
        if not visible.any():
            best = way[0] + (r0, c0)
        else:
            cand = cand[visible]
            gx, gy = self.plan.cell_to_world(cand[:, 0], cand[:, 1])
            straight = np.hypot(gx - x_m, gy - y_m)
            cost = straight + f.distance[cand[:, 0] - r0, cand[:, 1] - c0]
            near_best = cost <= cost.min() + self.config.aim_slack_m  # as short as the best, within the slack
            best = cand[near_best][np.argmax(straight[near_best])]
        self._aim = (f.goal_rc, (int(best[0]), int(best[1])))
        return self._aim[1]

    def _visible(self, f: _Field, x_m: float, y_m: float, cells: np.ndarray) -> np.ndarray:
        """``(K,)`` whether the straight segment from the robot to each of ``cells`` (``(K, 2)``) stays clear
        (:func:`~piprl.navigation.kernels.cells_in_view`)."""
        rr, cc = self.grid_cell(x_m, y_m)
        r0, _r1, c0, _c1 = f.window
        return cells_in_view(f.soft, r0, c0, *self.plan.grid_frame, float(x_m), float(y_m), rr, cc,
                             np.ascontiguousarray(cells, dtype=np.int64))

    def forward_clear(self, f: _Field, pose: Pose, turns: np.ndarray | None = None) -> np.ndarray:
        """Whether a nominal forward step from ``pose``, turned first by ``turns`` × 10° (default: not turned),
        stays on cells the robot believes free (sampled every 1 cm, as the robot checks its own moves)."""
        headings = np.array([pose.heading_deg]) if turns is None else pose.heading_deg + TURN_DEG * np.asarray(turns)
        r0, _r1, c0, _c1 = f.window
        return steps_clear(f.hard, r0, c0, *self.plan.grid_frame, pose.x_m, pose.y_m,
                           headings.astype(np.float64), self.config.forward_m, self._forward_samples)

    def action_towards(self, f: _Field, pose: Pose, stg_rc: tuple[int, int]) -> Action:
        """Forward when the aim is within the turn threshold and the step is clear (ANS). Otherwise turn, the
        short way, towards the nearest heading whose step is clear and that points within the threshold of
        the aim (or as near it as a clear heading gets)."""
        return self._decide(f, pose, stg_rc)[0]

    def _decide(self, f: _Field, pose: Pose, stg_rc: tuple[int, int]) -> tuple[Action, int]:
        """The action, and how many turns the chosen heading is away (1 for a forward step, 0 when unsure)."""
        x, y = self._centre(*stg_rc)
        off = wrap_deg(math.degrees(math.atan2(y - pose.y_m, x - pose.x_m)) - pose.heading_deg)
        thr = self._threshold(math.hypot(x - pose.x_m, y - pose.y_m))
        if abs(off) <= thr and self.forward_clear(f, pose)[0]:
            self._turn = None
            return Action.FORWARD, 1
        turns = self._turns
        clear = self.forward_clear(f, pose, turns)
        side = self._turn_under_way(f, pose)
        if not clear.any():  # no clear heading: keep turning one way
            return self._turning(f, pose, side or (1 if off > 0 else -1), 0, bool(side))
        miss = np.maximum(np.abs(wrap_deg(off - TURN_DEG * turns)) - thr, 0.0)
        away = (turns * (1.0 if off >= 0 else -1.0)) < 0  # on a tie, turn the way the goal lies
        i = np.flatnonzero(clear)[np.lexsort((away[clear], np.abs(turns[clear]), miss[clear]))[0]]
        k = int(turns[i])
        if k == 0:
            self._turn = None
            return Action.FORWARD, 1
        if side and k * side < 0:  # the best heading lies the other way: keep on unless that way is much shorter
            own = side * np.arange(1, HEADINGS)
            fits = self.forward_clear(f, pose, own) & (
                np.maximum(np.abs(wrap_deg(off - TURN_DEG * own)) - thr, 0.0) <= miss[i] + TURN_DEG)
            if fits.any() and TURN_DEG * (np.argmax(fits) + 1 - abs(k)) <= self.config.turn_commit_deg:
                return self._turning(f, pose, side, int(np.argmax(fits)) + 1, True)
        return self._turning(f, pose, 1 if k > 0 else -1, abs(k), bool(side))

    def _turning(self, f: _Field, pose: Pose, side: int, n: int, under_way: bool) -> tuple[Action, int]:
        """Turn ``side`` (+1 left, -1 right) towards a heading ``n`` turns away, and remember the turn (where it
        began: from here unless one is ``under_way``)."""
        x_m, y_m = (self._turn[1], self._turn[2]) if under_way else (pose.x_m, pose.y_m)
        self._turn = (f.goal_rc, x_m, y_m, side)
        return (Action.LEFT if side > 0 else Action.RIGHT), n

    def _turn_under_way(self, f: _Field, pose: Pose) -> int:
        """The direction of the turn in place this Option is in (+1 left, -1 right), 0 if none: the same goal, the
        robot still about where the turn began (a noisy turn shifts it by about 2 cm), commitment on."""
        turn = self._turn
        if (turn is None or self.config.turn_commit_deg <= 0 or turn[0] != f.goal_rc
                or math.hypot(pose.x_m - turn[1], pose.y_m - turn[2]) > 0.1):
            return 0
        return turn[3]

    def _threshold(self, distance_m):
        """Aim finely at far points, loosely at near ones: the miss beside the aim stays under the tolerance."""
        return np.maximum(self.config.turn_threshold_deg,
                          np.degrees(np.arctan2(self.config.lateral_tolerance_m, np.maximum(distance_m, 1e-6))))

    def _centre(self, r: int, c: int) -> tuple[float, float]:
        ox, oy, _ = self.plan.grid_frame
        return ox + c * self.res, oy - r * self.res

    def run(self, f: _Field, pose: Pose, stg_rc: tuple[int, int], limit: int,
            stop: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> tuple[Action, list[Pose]]:
        """On a map that never changes and with exact motion: the controller's next action and the poses after
        each of the run of identical actions it will choose from here, exactly as one call per action would
        (at most ``limit``). ``stop(xs, ys)`` says where the Option ends before deciding again (success or
        arrival). A turn repeats until the chosen heading; a forward step repeats while the aim stays, the
        next step is clear and the aim stays within the turn threshold."""
        action, k = self._decide(f, pose, stg_rc)
        if action != Action.FORWARD:
            turn = TURN_DEG if action == Action.LEFT else -TURN_DEG
            out, h = [], pose.heading_deg
            for _ in range(max(1, min(k, limit))):
                h = wrap_deg(h + turn)
                out.append(Pose(pose.x_m, pose.y_m, h))
            return action, out
        if limit <= 0:
            return action, []
        ax, ay = self._centre(*stg_rc)
        step = self.config.forward_m
        P = forward_poses(pose.x_m, pose.y_m, pose.heading_deg, step, limit)  # (limit, 3): where each step ends
        X, Y, H = P[:, 0], P[:, 1], P[:, 2]
        # after each step the controller takes another only if nothing stops it, the aim is ahead and in view,
        # the way is known from there and the next step is clear (the costly tests only as far as needed)
        dist = np.hypot(ax - X, ay - Y)
        go = (~stop(X, Y) & (dist > step)
              & (np.abs(wrap_deg(np.degrees(np.arctan2(ay - Y, ax - X)) - H)) <= self._threshold(dist)))
        last = first_stop(P, int(np.argmin(go)) if not go.all() else limit, f.window, self.plan.shape,
                          self.config.stg_cells, f.distance, f.soft, f.hard, ax, ay, step, self._forward_samples,
                          *self.plan.grid_frame)
        return action, [Pose(x, y, h) for x, y, h in P[:last + 1].tolist()]

    def collision_cells(self, pose: Pose) -> list[tuple[int, int]]:
        """After a blocked forward move, the cells it most likely hit: just beyond the front of the robot's disc,
        straight ahead and 20° either side."""
        d = self.config.radius_m + self.res / 2
        out = []
        for a in (-20.0, 0.0, 20.0):
            th = math.radians(pose.heading_deg + a)
            r, c = self.cell(pose.x_m + d * math.cos(th), pose.y_m + d * math.sin(th))
            if self.plan.inside(r, c):
                out.append((r, c))
        return out
