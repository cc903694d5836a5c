"""The compiled ray marching answers bit for bit what the NumPy code it replaced answered: depth readings, SLAM's
map after many scans, and where a move first touches an obstacle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piprl.perception.slam import Slam, SlamConfig
from piprl.world import DepthSensor, Pose, load_bundled
from piprl.world.raycast import first_contact


@pytest.fixture(scope="module")
def plan():
    return load_bundled("Hometown")


def poses(plan, n, seed):
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero(plan.traversable(0.10))
    i = rng.integers(len(rows), size=n)
    x, y = plan.cell_to_world(rows[i], cols[i])
    return [Pose(float(a), float(b), float(h)) for a, b, h in
            zip(x + rng.uniform(-0.025, 0.025, n), y + rng.uniform(-0.025, 0.025, n), rng.uniform(-180, 180, n),
                strict=True)]


def reference_scan(sensor: DepthSensor, pose: Pose) -> np.ndarray:
    plan, cfg = sensor.plan, sensor.config
    ranges = np.arange(plan.resolution_m * cfg.step_fraction, cfg.max_range_m + plan.resolution_m * cfg.step_fraction
                       / 2, plan.resolution_m * cfg.step_fraction)
    ang = np.radians(pose.heading_deg + cfg.ray_offsets_deg)
    row, col = plan.world_to_cell(pose.x_m + np.cos(ang)[:, None] * ranges, pose.y_m + np.sin(ang)[:, None] * ranges)
    h, w = plan.shape
    hit = np.pad(~plan.free, 1, constant_values=True)[np.clip(row + 1, 0, h + 1), np.clip(col + 1, 0, w + 1)]
    out = np.where(hit.any(axis=1), ranges[hit.argmax(axis=1)], cfg.max_range_m)
    return np.minimum(out, cfg.max_range_m)


def test_depth_scan_as_the_vectorised_march(plan):
    sensor = DepthSensor(plan)
    readings = []
    for pose in poses(plan, 100, 0):
        scan = sensor.scan(pose)
        assert np.array_equal(scan, reference_scan(sensor, pose))
        readings.append(scan)
    assert (np.concatenate(readings) < sensor.config.max_range_m).mean() > 0.2  # walls seen, and open floor


def reference_integrate(slam: Slam, pose: Pose, scan_m: np.ndarray) -> np.ndarray:
    """The old NumPy integration (into ``slam.logodds``/``explored``); returns the cells that flipped."""
    cfg, frame = slam.config, slam.frame
    ang = np.radians(pose.heading_deg + slam.depth.ray_offsets_deg)
    steps, r = slam._ray_steps, np.asarray(scan_m)[:, None]
    rows, cols = frame.world_to_cell(pose.x_m + np.cos(ang)[:, None] * steps, pose.y_m + np.sin(ang)[:, None] * steps)
    free = frame.inside(rows, cols) & (steps[None, :] < r - frame.resolution_m / 2)
    cells = rows[free] * frame.shape[1] + cols[free]
    hit = np.asarray(scan_m) < slam.depth.max_range_m - 1e-6
    hr, hc = frame.world_to_cell(pose.x_m + np.cos(ang[hit]) * r[hit, 0], pose.y_m + np.sin(ang[hit]) * r[hit, 0])
    inside = frame.inside(hr, hc)
    hcells = np.unique(hr[inside] * frame.shape[1] + hc[inside])
    touched = np.r_[cells, hcells]
    was = slam.logodds.flat[touched] > cfg.obstacle_logodds
    slam.explored.flat[cells] = True
    slam.logodds.flat[cells] += cfg.miss_logodds
    slam.logodds.flat[hcells] += cfg.hit_logodds
    slam.explored.flat[hcells] = True
    slam.logodds.flat[touched] = np.clip(slam.logodds.flat[touched], -cfg.clamp_logodds, cfg.clamp_logodds)
    return np.unique(touched[was != (slam.logodds.flat[touched] > cfg.obstacle_logodds)])


@pytest.mark.parametrize("config", [SlamConfig(), SlamConfig(hit_logodds=0.7, miss_logodds=-0.3, clamp_logodds=2.0,
                                                             obstacle_logodds=0.85)])
def test_slam_integration_as_the_vectorised_one(plan, config):
    # a walk of many scans: hits, misses, clamping and flips back and forth all occur
    sensor = DepthSensor(plan)
    walk = poses(plan, 150, 1)
    a, b = Slam(plan, walk[0], sensor.config, config), Slam(plan, walk[0], sensor.config, config)
    flips = 0
    for pose in walk:
        scan = sensor.scan(Pose(pose.x_m + 0.03, pose.y_m, pose.heading_deg))  # a slightly wrong pose: conflicts
        a.integrate(pose, scan)
        expected = reference_integrate(b, pose, scan)
        assert np.array_equal(a.changed, expected)
        flips += len(expected)
    assert np.array_equal(a.logodds, b.logodds) and np.array_equal(a.explored, b.explored)
    assert flips > 1000 and (np.abs(a.logodds) == config.clamp_logodds).any()


def test_first_contact_as_the_sampled_clearance(plan):
    (ox, oy), res = plan.origin_m, plan.resolution_m
    contacts = set()
    for pose in poses(plan, 300, 2):
        th = math.radians(pose.heading_deg)
        wx, wy = math.cos(th) * 0.6, math.sin(th) * 0.6
        n = max(1, math.ceil(math.hypot(wx, wy) / 0.01))
        t = np.arange(1, n + 1) / n
        blocked = np.flatnonzero(plan.distance_to_obstacle_m(pose.x_m + t * wx, pose.y_m + t * wy) < 0.10)
        expected = int(blocked[0]) if blocked.size else -1
        assert first_contact(plan.clearance_m, ox, oy, res, pose.x_m, pose.y_m, wx, wy, n, 0.10) == expected
        contacts.add(expected >= 0)
    assert contacts == {True, False}
