"""The camera's object detector (YOLO in the paper) as a geometric model: where the transmitter is, when seen."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from piprl.checks import Range, check_ranges, positive
from piprl.world.floorplan import FloorPlan
from piprl.world.robot import Pose


@dataclass(frozen=True)
class DetectorConfig:
    """What the detector sees.

    The target is seen when it lies inside the camera's ``fov_deg`` view, in line of sight on the true map
    and within ``range_m``; a visible target is still missed with probability ``miss_probability`` per look.

    Attributes:
        range_m: the farthest a transmitter in view is detected.
        fov_deg: the camera's horizontal field of view, centred on the heading.
        miss_probability: the chance that one look misses a transmitter in view.
    """

    range_m: float = 6.0
    fov_deg: float = 90.0
    miss_probability: float = 0.1

    RANGES: ClassVar[dict[str, Range]] = {"range_m": positive(100), "fov_deg": positive(360),
                                          "miss_probability": Range(0, 1)}

    def __post_init__(self):
        check_ranges(self, self.RANGES)


class Detector:
    """Looks for the transmitter from the robot's true pose; reports it in the robot's frame.

    A detection is ``(forward_m, left_m)``: the transmitter's offset from the camera, x along the heading and
    y to the left, in metres (what a detector with depth gives); ``None`` when not seen. The robot places a
    detection in its map with its own pose estimate, so its localisation error carries into the approach.
    """

    def __init__(self, plan: FloorPlan, target_xy: tuple[float, float], config: DetectorConfig = DetectorConfig()):
        self.plan, self.target_xy, self.config = plan, target_xy, config

    def look(self, pose: Pose, rng: np.random.Generator) -> tuple[float, float] | None:
        cfg = self.config
        tx, ty = self.target_xy
        dist = math.hypot(tx - pose.x_m, ty - pose.y_m)
        bearing = math.degrees(math.atan2(ty - pose.y_m, tx - pose.x_m))
        off = (bearing - pose.heading_deg + 180) % 360 - 180
        if dist > cfg.range_m or abs(off) > cfg.fov_deg / 2:
            return None
        n = max(2, int(dist / (self.plan.resolution_m / 2)))
        if not self.plan.is_free(np.linspace(pose.x_m, tx, n), np.linspace(pose.y_m, ty, n)).all():
            return None
        if rng.random() < cfg.miss_probability:
            return None
        return dist * math.cos(math.radians(off)), dist * math.sin(math.radians(off))
