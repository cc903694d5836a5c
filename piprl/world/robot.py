"""The robot's low-level world: pose, F/L/R actions with actuation noise, collisions and odometry."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum
from functools import cached_property

import numpy as np

from piprl.errors import BadValue
from piprl.world.floorplan import ROBOT_RADIUS_M, FloorPlan
from piprl.world.noise import ACTUATION_NOISE, ODOMETRY_NOISE
from piprl.world.raycast import first_contact


class Action(IntEnum):
    """The three navigation actions: 0.25 m forward, 10° turn left (counter-clockwise), 10° turn right."""

    FORWARD = 0
    LEFT = 1
    RIGHT = 2

    @property
    def code(self) -> str:
        return "FLR"[self.value]


@dataclass(frozen=True)
class Pose:
    """A planar pose: world position in metres; heading in degrees, counter-clockwise from +x."""

    x_m: float
    y_m: float
    heading_deg: float

    def compose(self, dx_m: float, dy_m: float, dtheta_deg: float) -> Pose:
        """The pose reached by moving ``(dx_m, dy_m)`` in this pose's body frame (x forward, y left), then
        turning by ``dtheta_deg``."""
        th = math.radians(self.heading_deg)
        c, s = math.cos(th), math.sin(th)
        return Pose(self.x_m + c * dx_m - s * dy_m, self.y_m + s * dx_m + c * dy_m,
                    wrap_deg(self.heading_deg + dtheta_deg))

    def delta_to(self, other: Pose) -> tuple[float, float, float]:
        """``(dx_m, dy_m, dtheta_deg)`` of ``other`` in this pose's body frame; inverse of :meth:`compose`."""
        th = math.radians(self.heading_deg)
        c, s = math.cos(th), math.sin(th)
        ex, ey = other.x_m - self.x_m, other.y_m - self.y_m
        return c * ex + s * ey, -s * ex + c * ey, wrap_deg(other.heading_deg - self.heading_deg)

    def as_array(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.heading_deg])


def wrap_deg(a):
    """Wrap angles in degrees to (-180, 180]."""
    if type(a) is float:  # the hot path of the Option: plain floats, the same arithmetic without NumPy
        return -((180.0 - a) % 360.0) + 180.0
    w = -((180.0 - np.asarray(a, dtype=float)) % 360.0) + 180.0
    return float(w) if np.ndim(w) == 0 else w


TURN_DEG = 10.0  # the paper's L and R actions; ANS's noise models were fitted to turns of this size
HEADINGS = round(360 / TURN_DEG)  # the headings a robot of such turns can face: 36


@dataclass(frozen=True)
class RobotConfig:
    """How the robot moves and senses its motion.

    Attributes:
        radius_m: body radius for collisions (LoCoBot, 0.10 m).
        forward_m: nominal forward step; the noisy step averages 0.2456 m (ANS fit).
        turn_deg: nominal turn; noisy turns average about 11.2° (ANS fit).
        actuation_noise: sample the ANS actuation mixtures; ``False`` moves exactly by the nominal step.
        odometry_noise: add the ANS odometry-noise mixtures to the reported motion.
        collision_step_m: resolution at which a forward move is checked against obstacles.
        slide: a blocked move goes on along the obstacle (the rest of the move projected onto the obstacle's
            surface), as Habitat-Sim's agents do by default; ``False`` stops at the contact.
    """

    radius_m: float = ROBOT_RADIUS_M
    forward_m: float = 0.25
    turn_deg: float = TURN_DEG
    actuation_noise: bool = True
    odometry_noise: bool = True
    collision_step_m: float = 0.01
    slide: bool = True

    @classmethod
    def noiseless(cls, **kw) -> RobotConfig:
        return cls(actuation_noise=False, odometry_noise=False, **kw)


@dataclass(frozen=True)
class StepResult:
    """What one action did.

    Attributes:
        pose: the true pose after the action.
        odometry: the reported motion ``(dx_m, dy_m, dtheta_deg)`` in the previous pose's body frame.
        collided: a forward move was cut short by an obstacle.
        moved_m: distance actually travelled.
    """

    pose: Pose
    odometry: tuple[float, float, float]
    collided: bool
    moved_m: float


class Robot:
    """A disc robot on a :class:`FloorPlan`.

    A forward move follows the sampled displacement in ``collision_step_m`` increments and stops at the
    last position where the disc clears every obstacle; the sampled heading change is still applied, and
    the result reports ``collided=True`` (the robot does not slide along walls). Turns happen in place
    plus the small sampled drift, which is also collision-checked. Odometry reports the motion that
    actually happened plus odometry noise, so a blocked move is visible in the reading.

    All randomness comes from ``rng``.
    """

    def __init__(self, plan: FloorPlan, pose: Pose, rng: np.random.Generator,
                 config: RobotConfig = RobotConfig()):
        self.plan, self.config, self.rng = plan, config, rng
        if not self.clear(pose.x_m, pose.y_m):
            raise BadValue(f"start pose ({pose.x_m:.2f}, {pose.y_m:.2f}) collides with an obstacle "
                             f"in {plan.name or 'the floor plan'}")
        self.pose = replace(pose, heading_deg=wrap_deg(pose.heading_deg))

    def clear(self, x_m: float, y_m: float) -> bool:
        """Whether the robot's disc at ``(x_m, y_m)`` touches no obstacle (clearance map, nearest cell)."""
        return bool(self.plan.distance_to_obstacle_m(x_m, y_m) >= self.config.radius_m)

    def intended_motion(self, action: Action) -> np.ndarray:
        """The body-frame motion ``(dx_m, dy_m, dtheta_deg)`` the actuators produce for ``action``."""
        action = Action(action)
        cfg = self.config
        if cfg.actuation_noise:
            m = ACTUATION_NOISE[action.code].sample(self.rng)
            # the fitted mixtures describe 0.25 m and 10° commands; rescale for other step sizes
            return m * np.array([cfg.forward_m / 0.25 if action is Action.FORWARD else 1.0, 1.0,
                                 1.0 if action is Action.FORWARD else cfg.turn_deg / TURN_DEG])
        return np.array({Action.FORWARD: (cfg.forward_m, 0.0, 0.0), Action.LEFT: (0.0, 0.0, cfg.turn_deg),
                         Action.RIGHT: (0.0, 0.0, -cfg.turn_deg)}[action])

    def step(self, action: Action) -> StepResult:
        """Execute one action and return what happened; updates :attr:`pose`."""
        action = Action(action)
        dx, dy, dth = self.intended_motion(action)
        start = self.pose
        th = math.radians(start.heading_deg)
        wx, wy = math.cos(th) * dx - math.sin(th) * dy, math.sin(th) * dx + math.cos(th) * dy  # world frame
        x, y, collided = self._advance(start.x_m, start.y_m, wx, wy)
        if collided and self.config.slide:
            x, y = self._slide(x, y, start.x_m + wx - x, start.y_m + wy - y)
        moved = math.hypot(x - start.x_m, y - start.y_m)
        end = Pose(x, y, wrap_deg(start.heading_deg + dth))
        self.pose = end
        true_delta = np.array(start.delta_to(end))
        if self.config.odometry_noise:
            true_delta = true_delta + ODOMETRY_NOISE[action.code].sample(self.rng)
        return StepResult(end, tuple(float(v) for v in true_delta), collided, moved)

    def _advance(self, x: float, y: float, wx: float, wy: float) -> tuple[float, float, bool]:
        """Move by ``(wx, wy)`` (world frame, m) in ``collision_step_m`` steps; stop at the last clear one."""
        n = max(1, math.ceil(math.hypot(wx, wy) / self.config.collision_step_m))
        first = first_contact(self.plan.clearance_m, *self.plan.grid_frame, float(x), float(y), float(wx), float(wy),
                              n, float(self.config.radius_m))
        if first < 0:
            return x + wx, y + wy, False
        frac = first / n  # the last clear sub-step
        return x + frac * wx, y + frac * wy, True

    def _slide(self, x: float, y: float, rx: float, ry: float) -> tuple[float, float]:
        """After a contact at ``(x, y)``, move on by the part of the rest ``(rx, ry)`` along the obstacle."""
        gy, gx = self._clearance_gradient
        r, c = self.plan.world_to_cell(x, y)
        r, c = int(np.clip(r, 0, gx.shape[0] - 1)), int(np.clip(c, 0, gx.shape[1] - 1))
        nx, ny = float(gx[r, c]), float(-gy[r, c])  # rows grow downwards: world y is minus the row direction
        norm = math.hypot(nx, ny)
        if norm == 0:
            return x, y
        nx, ny = nx / norm, ny / norm
        along = rx * -ny + ry * nx
        x2, y2, _ = self._advance(x, y, along * -ny, along * nx)
        return x2, y2

    @cached_property
    def _clearance_gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """``(d/drow, d/dcol)`` of the clearance map: pointing away from obstacles."""
        return np.gradient(self.plan.clearance_m)
