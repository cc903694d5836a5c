"""SLAM on small real plans: the map it builds, and the correction scan matching makes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from piprl.perception.slam import Slam, SlamConfig, pose_error
from piprl.world import Action, DepthSensor, Pose, Robot, RobotConfig
from tests.conftest import box_room


def test_a_full_turn_maps_the_room(rng):
    plan = box_room(81, 61)  # 4 m × 3 m: every wall within the 3.2 m range from the middle
    robot = Robot(plan, Pose(2.0, -1.5, 0.0), rng, RobotConfig.noiseless())
    depth = DepthSensor(plan)
    slam = Slam(plan, robot.pose)
    slam.integrate(robot.pose, depth.scan(robot.pose))
    for _ in range(36):
        r = robot.step(Action.LEFT)
        slam.update(r.odometry, depth.scan(robot.pose))
    walls = plan.mask("wall")
    inner_edge = walls & np.roll(plan.free, 1, 0) | walls & np.roll(plan.free, -1, 0) | \
        walls & np.roll(plan.free, 1, 1) | walls & np.roll(plan.free, -1, 1)
    # 91 rays leave gaps of a cell or two at grazing angles; the robot-radius dilation closes them
    near_mapped = ndimage.binary_dilation(slam.obstacle_map(), iterations=2)
    assert near_mapped[inner_edge].mean() > 0.95
    assert not slam.obstacle_map()[plan.clearance_m > 0.3].any()  # the open floor is not
    assert slam.explored[plan.free].mean() > 0.9
    assert pose_error(slam.pose, robot.pose)[0] < 0.05
    channels = slam.as_channels()
    assert channels.shape == (2, 61, 81) and channels.dtype == np.float32


def test_scan_matching_removes_an_odometry_offset():
    plan = box_room(81, 61)
    depth = DepthSensor(plan)
    true = Pose(2.0, -1.5, 0.0)
    slam = Slam(plan, true, config=SlamConfig(scan_matching=True))
    for h in range(0, 360, 30):
        slam.integrate(Pose(2.0, -1.5, h), depth.scan(Pose(2.0, -1.5, h)))
    seen = Pose(2.0, -1.5, 30.0)
    corrected = slam.match(Pose(2.05, -1.475, 32.0), depth.scan(seen))
    assert pose_error(corrected, seen)[0] < pose_error(Pose(2.05, -1.475, 32.0), seen)[0]
    assert pose_error(corrected, seen)[1] < 2.0


def test_likelihood_field_kept_current_matches_a_fresh_one(rng):
    # the scan matcher's field is updated cell by cell as cells turn obstacle or free; it must equal the
    # field computed afresh from the map (nearest obstacle cell within 3 sigma, the robust floor beyond)
    plan = box_room(81, 61)
    robot = Robot(plan, Pose(2.0, -1.5, 0.0), rng)
    depth = DepthSensor(plan)
    slam = Slam(plan, robot.pose, config=SlamConfig(scan_matching=True))
    slam.integrate(robot.pose, depth.scan(robot.pose))
    for a in [Action.LEFT] * 20 + [Action.FORWARD] * 3 + [Action.RIGHT] * 10:
        r = robot.step(a)
        slam.update(r.odometry, depth.scan(robot.pose))
    d = ndimage.distance_transform_edt(~slam.obstacle_map()) * plan.resolution_m
    sigma = slam.config.sigma_m
    fresh = np.where(d <= 3 * sigma + 1e-9, np.log(0.1 + np.exp(-0.5 * (d / sigma) ** 2)), np.log(0.1))
    k = slam._k
    np.testing.assert_allclose(slam._field[k:-k, k:-k], fresh, atol=1e-12)


def test_match_refuses_when_its_field_is_not_kept():
    plan = box_room(81, 61)
    with pytest.raises(ValueError, match="scan_matching=True"):
        Slam(plan, Pose(2.0, -1.5, 0.0)).match(Pose(2.0, -1.5, 0.0), np.full(91, 1.0))


def test_calibrated_odometry_survives_a_half_turn_in_place():
    # ANS's turns shift the robot ~2 cm sideways that the raw reading does not report: 18 turns in place
    # leave raw dead reckoning ~0.2 m off; calibrated, the estimate stays within a few centimetres
    plan = box_room(81, 61)
    errors = {}
    for calibrated in (True, False):
        robot = Robot(plan, Pose(2.0, -1.5, 0.0), np.random.default_rng(3))
        depth = DepthSensor(plan)
        slam = Slam(plan, robot.pose, config=SlamConfig(calibrated_odometry=calibrated))
        for _ in range(18):
            r = robot.step(Action.LEFT)
            slam.update(r.odometry, depth.scan(robot.pose), Action.LEFT)
        errors[calibrated] = pose_error(slam.pose, robot.pose)[0]
    assert errors[True] < 0.03 < 0.1 < errors[False], errors


def test_a_known_map_starts_as_the_true_one_and_scans_go_on_updating_it(rng):
    plan = box_room(81, 61)
    start = Pose(2.0, -1.5, 0.0)
    for matching in (False, True):
        slam = Slam(plan, start, config=SlamConfig(scan_matching=matching), known_obstacles=~plan.free)
        assert np.array_equal(slam.obstacle_map(), ~plan.free) and slam.explored.all()
        if matching:  # the scan matcher's field knows the given walls as if they had been seen
            d = ndimage.distance_transform_edt(plan.free) * plan.resolution_m
            sigma, k = slam.config.sigma_m, slam._k
            fresh = np.where(d <= 3 * sigma + 1e-9, np.log(0.1 + np.exp(-0.5 * (d / sigma) ** 2)), np.log(0.1))
            np.testing.assert_allclose(slam._field[k:-k, k:-k], fresh, atol=1e-12)
    wrong = ~plan.free
    wrong[30, 60] = True  # a pillar 1 m ahead that the given map has and the room does not
    slam = Slam(plan, start, known_obstacles=wrong)
    for _ in range(20):  # rays through the pillar's cell clear it, as certain as the map began
        slam.integrate(start, DepthSensor(plan).scan(start))
    assert not slam.obstacle_map()[30, 60]
    with pytest.raises(ValueError, match="known_obstacles has shape"):
        Slam(plan, start, known_obstacles=np.zeros((3, 3), dtype=bool))
