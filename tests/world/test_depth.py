"""The depth sensor against true distances in a box room."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.world import DepthSensor, DepthSensorConfig, Pose


def true_box_distance(x, y, angle_deg, x_lo, x_hi, y_lo, y_hi):
    """Distance from (x, y) along angle to the inner boundary of an axis-aligned box."""
    dx, dy = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    with np.errstate(divide="ignore"):
        tx = np.where(dx > 0, (x_hi - x) / dx, np.where(dx < 0, (x_lo - x) / dx, np.inf))
        ty = np.where(dy > 0, (y_hi - y) / dy, np.where(dy < 0, (y_lo - y) / dy, np.inf))
    return np.minimum(tx, ty)


@pytest.mark.parametrize("heading", [0.0, 37.0, 90.0, -135.0, 180.0])
def test_box_room_depth_within_one_cell(box, heading):
    # box: 81 × 61 cells, walls 2 cells thick: free cell edges at x 0.075..3.925, y -2.925..-0.075
    sensor = DepthSensor(box, DepthSensorConfig(max_range_m=10.0))
    pose = Pose(1.3, -1.1, heading)
    depth = sensor.scan(pose)
    angles = heading + sensor.config.ray_offsets_deg
    expected = true_box_distance(1.3, -1.1, angles, 0.075, 3.925, -2.925, -0.075)
    assert depth.shape == (91,)
    assert np.abs(depth - expected).max() <= 0.05


def test_range_limit_and_fov(box):
    sensor = DepthSensor(box)  # defaults: 90°, 91 rays, 3.2 m
    depth = sensor.scan(Pose(0.5, -1.5, 0.0))  # 3.4 m of floor ahead
    assert depth[45] == pytest.approx(3.2)
    assert sensor.config.ray_offsets_deg[[0, -1]].tolist() == [45.0, -45.0]
    with pytest.raises(ValueError):
        DepthSensorConfig(fov_deg=0)
