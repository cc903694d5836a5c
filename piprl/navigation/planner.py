"""The Fast-Marching planner on an occupancy map, ANS's short-term goal, and its deterministic local controller."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import skfmm
from scipy import ndimage

from piprl.world.floorplan import ROBOT_RADIUS_M, FloorPlan
from piprl.world.robot import Action, Pose, wrap_deg


@dataclass(frozen=True)
class PlannerConfig:
    """Planning settings (ANS).

    Attributes:
        radius_m: obstacles are dilated by the robot radius.
        stg_cells: the short-term goal is the best cell within this many cells of the robot (5 = 25 cm).
        turn_threshold_deg: the controller turns when the short-term goal is more than this far off.
        collision_length_m, collision_width_m: the block marked ahead after a blocked forward move.
        blocked_move_m: a forward step shorter than this counts as blocked.
        margin_m: the planner works on the box around robot and goal grown by this much.
    """

    radius_m: float = ROBOT_RADIUS_M
    stg_cells: int = 5
    turn_threshold_deg: float = 15.0
    collision_length_m: float = 0.15
    collision_width_m: float = 0.25
    blocked_move_m: float = 0.20
    margin_m: float = 3.0


def dilate(obstacle: np.ndarray, radius_m: float, resolution_m: float) -> np.ndarray:
    """Grow obstacles by a disc of ``radius_m`` (cells whose centre is within the radius)."""
    r = math.ceil(radius_m / resolution_m)
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return ndimage.binary_dilation(obstacle, structure=(xx**2 + yy**2) * resolution_m**2 <= radius_m**2)


def distance_field(blocked: np.ndarray, goal_rc: tuple[int, int], resolution_m: float) -> np.ndarray:
    """``(H, W)`` Fast-Marching distance in metres from ``goal_rc`` over unblocked cells; ``inf`` elsewhere."""
    blocked = blocked.copy()
    r, c = goal_rc
    blocked[max(0, r - 1):r + 2, max(0, c - 1):c + 2] = False  # the front needs room to start from
    phi = np.ones(blocked.shape)
    phi[goal_rc] = -1.0
    d = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=resolution_m)
    out = np.where(np.ma.getmaskarray(d), np.inf, np.ma.getdata(d) + resolution_m / 2)
    out[goal_rc] = 0.0
    return out


def nearest_free(blocked: np.ndarray, rc: tuple[int, int]) -> tuple[int, int]:
    """The unblocked cell nearest to ``rc`` (clipped onto the grid first)."""
    h, w = blocked.shape
    r, c = int(np.clip(rc[0], 0, h - 1)), int(np.clip(rc[1], 0, w - 1))
    if not blocked[r, c]:
        return r, c
    _, (ri, ci) = ndimage.distance_transform_edt(blocked, return_indices=True)
    return int(ri[r, c]), int(ci[r, c])


class Planner:
    """Plans on a changing occupancy map towards one goal; recomputes the distance field only when needed."""

    def __init__(self, plan: FloorPlan, config: PlannerConfig = PlannerConfig()):
        self.plan, self.config = plan, config
        self._key: tuple | None = None
        self._field: np.ndarray | None = None
        self.goal_rc: tuple[int, int] | None = None

    def field(self, obstacle: np.ndarray, goal_xy: tuple[float, float], robot_xy: tuple[float, float]
              ) -> np.ndarray:
        """Distance to the goal over the dilated ``obstacle`` map (unexplored cells count as free).

        Fast Marching runs on the box spanning robot and goal plus ``margin_m``; cells outside read inf.
        """
        res, h, w = self.plan.resolution_m, *self.plan.shape
        m = int(self.config.margin_m / res)
        (gr, gc), (rr, rc) = self.plan.world_to_cell(*goal_xy), self.plan.world_to_cell(*robot_xy)
        box = (max(0, min(gr, rr) - m), min(h, max(gr, rr) + m + 1), max(0, min(gc, rc) - m),
               min(w, max(gc, rc) + m + 1))
        for r0, r1, c0, c1 in (box, (0, h, 0, w)):  # the whole map when the box has no way through
            key = (hash(obstacle[r0:r1, c0:c1].tobytes()), goal_xy, r0, r1, c0, c1)
            if key != self._key:
                blocked = dilate(obstacle[r0:r1, c0:c1], self.config.radius_m, res)
                g = nearest_free(blocked, (gr - r0, gc - c0))
                self.goal_rc = (g[0] + r0, g[1] + c0)
                self._field = np.full(self.plan.shape, np.inf)
                self._field[r0:r1, c0:c1] = distance_field(blocked, g, res)
                self._key = key
            if 0 <= rr < h and 0 <= rc < w and np.isfinite(self._field[rr, rc]):
                break
        return self._field

    def short_term_goal(self, field: np.ndarray, pose: Pose) -> tuple[int, int] | None:
        """ANS: the cell within ``stg_cells`` of the robot with the smallest distance; None if none is finite."""
        r0, c0 = self.plan.world_to_cell(pose.x_m, pose.y_m)
        k = self.config.stg_cells
        h, w = field.shape
        rs, cs = slice(max(0, r0 - k), min(h, r0 + k + 1)), slice(max(0, c0 - k), min(w, c0 + k + 1))
        window = field[rs, cs]
        if not np.isfinite(window).any():
            return None
        yy, xx = np.mgrid[rs, cs]
        inside = (yy - r0) ** 2 + (xx - c0) ** 2 <= k * k
        window = np.where(inside, window, np.inf)
        i = np.unravel_index(np.argmin(window), window.shape)
        return int(yy[i]), int(xx[i])

    def action_towards(self, pose: Pose, stg_rc: tuple[int, int]) -> Action:
        """The deterministic local controller: turn if the goal is more than 15° off, else forward."""
        x, y = self.plan.cell_to_world(*stg_rc)
        bearing = math.degrees(math.atan2(float(y) - pose.y_m, float(x) - pose.x_m))
        off = wrap_deg(bearing - pose.heading_deg)
        if abs(off) > self.config.turn_threshold_deg:
            return Action.LEFT if off > 0 else Action.RIGHT
        return Action.FORWARD

    def mark_collision(self, obstacle: np.ndarray, pose: Pose) -> None:
        """Mark a block of ``collision_length_m`` × ``collision_width_m`` just ahead of the robot (in place)."""
        cfg = self.config
        th = math.radians(pose.heading_deg)
        ahead = np.arange(cfg.radius_m, cfg.radius_m + cfg.collision_length_m + 1e-9, self.plan.resolution_m / 2)
        side = np.arange(-cfg.collision_width_m / 2, cfg.collision_width_m / 2 + 1e-9, self.plan.resolution_m / 2)
        a, s = np.meshgrid(ahead, side)
        xs = pose.x_m + a * math.cos(th) - s * math.sin(th)
        ys = pose.y_m + a * math.sin(th) + s * math.cos(th)
        r, c = self.plan.world_to_cell(xs, ys)
        ok = self.plan.inside(r, c)
        obstacle[r[ok], c[ok]] = True
