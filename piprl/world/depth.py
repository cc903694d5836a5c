"""A planar depth sensor: rays cast on the occupancy grid across the camera's horizontal field of view."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from piprl.checks import Range, check_ranges, positive, whole
from piprl.world.floorplan import FloorPlan
from piprl.world.raycast import first_hits
from piprl.world.robot import Pose


@dataclass(frozen=True)
class DepthSensorConfig:
    """The depth sensor's geometry.

    Defaults follow the paper's LoCoBot agent as ANS uses it: a 90° horizontal field of view and a
    3.2 m range (ANS's 64-cell vision range); one ray per degree (91 rays, left edge first).

    Attributes:
        fov_deg: horizontal field of view, centred on the heading.
        num_rays: rays across the field of view, evenly spaced, edges included.
        max_range_m: readings beyond this are reported as ``max_range_m``.
        step_fraction: ray-marching step as a fraction of the grid cell.
    """

    fov_deg: float = 90.0
    num_rays: int = 91
    max_range_m: float = 3.2
    step_fraction: float = 0.25

    RANGES: ClassVar[dict[str, Range]] = {
        "fov_deg": Range(0, 360, low_open=True, high_open=True),
        "num_rays": whole(1, 3600, why="every step casts each ray"), "max_range_m": positive(100),
        "step_fraction": Range(0.01, 1, why="a ray marches max_range_m / (step_fraction × cell) steps")}

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES)

    @cached_property
    def ray_offsets_deg(self) -> np.ndarray:
        """``(num_rays,)`` ray directions relative to the heading, from +fov/2 (left) to -fov/2 (right)."""
        if self.num_rays == 1:
            return np.zeros(1)
        return np.linspace(self.fov_deg / 2, -self.fov_deg / 2, self.num_rays)


class DepthSensor:
    """Casts rays on a floor plan's obstacle cells (walls, furniture and unknown cells all block).

    ``scan(pose)`` returns ``(num_rays,)`` distances in metres from the robot's centre to the first
    obstacle cell along each ray, ``max_range_m`` where none is within range. Marching samples every
    ``step_fraction`` of a cell, so readings are within a cell of the true distance.
    """

    def __init__(self, plan: FloorPlan, config: DepthSensorConfig = DepthSensorConfig()):
        self.plan, self.config = plan, config
        step = plan.resolution_m * config.step_fraction
        self._ranges = np.arange(step, config.max_range_m + step / 2, step)  # (K,)
        self._blocked = np.pad(~plan.free, 1, constant_values=True)  # off-grid blocks too

    def scan(self, pose: Pose) -> np.ndarray:
        ang = np.radians(pose.heading_deg + self.config.ray_offsets_deg)  # (N,)
        return first_hits(self._blocked, *self.plan.grid_frame, float(pose.x_m), float(pose.y_m), np.cos(ang),
                          np.sin(ang), self._ranges, float(self.config.max_range_m))
