"""The robot: noisy and noiseless motion, collisions, odometry."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.world import Action, Pose, Robot, RobotConfig, wrap_deg
from piprl.world.noise import ACTUATION_NOISE
from tests.conftest import box_room


def big_room():
    return box_room(400, 400)  # 20 m × 20 m, so 10,000 draws never meet a wall


def test_noisy_forward_average(rng):
    robot = Robot(big_room(), Pose(10.0, -10.0, 0.0), rng)
    moves = []
    for _ in range(10_000):
        robot.pose = Pose(10.0, -10.0, 0.0)
        moves.append(robot.step(Action.FORWARD).moved_m)
    assert np.mean(moves) == pytest.approx(0.2456, abs=0.001)


def test_noisy_turns(rng):
    robot = Robot(big_room(), Pose(10.0, -10.0, 0.0), rng)
    left, right = [], []
    for _ in range(2_000):
        robot.pose = Pose(10.0, -10.0, 0.0)
        left.append(robot.step(Action.LEFT).pose.heading_deg)
        robot.pose = Pose(10.0, -10.0, 0.0)
        right.append(robot.step(Action.RIGHT).pose.heading_deg)
    # left is counter-clockwise (heading grows), right clockwise; both ≈ 11.2° (ANS fit)
    assert np.mean(left) == pytest.approx(11.26, abs=0.05)
    assert np.mean(right) == pytest.approx(-11.09, abs=0.05)
    assert ACTUATION_NOISE["L"].mean[2] == pytest.approx(11.26, abs=0.01)


def test_noiseless_is_exact(rng):
    robot = Robot(big_room(), Pose(10.0, -10.0, 90.0), rng, RobotConfig.noiseless())
    r = robot.step(Action.FORWARD)
    assert (r.pose.x_m, r.pose.y_m, r.pose.heading_deg) == pytest.approx((10.0, -9.75, 90.0), abs=1e-12)
    assert r.odometry == pytest.approx((0.25, 0.0, 0.0), abs=1e-12)
    for _ in range(36):
        robot.step(Action.LEFT)
    assert robot.pose.heading_deg == pytest.approx(90.0, abs=1e-9)
    robot.step(Action.RIGHT)
    assert robot.pose.heading_deg == pytest.approx(80.0, abs=1e-9)


def test_blocked_forward_stops_at_the_wall(rng):
    plan = box_room(41, 41)  # inner wall edge at x = 1.925 m
    robot = Robot(plan, Pose(1.6, -1.0, 0.0), rng, RobotConfig.noiseless())
    r = robot.step(Action.FORWARD)
    assert r.collided and r.moved_m < 0.25
    assert r.pose.x_m + 0.10 <= 1.925 + 0.05  # the disc stays out of the wall (to a cell)
    again = robot.step(Action.FORWARD)
    assert again.collided and again.moved_m == pytest.approx(0.0, abs=0.011)
    assert again.odometry[0] == pytest.approx(again.moved_m, abs=1e-9)


def test_odometry_noise_is_separate_from_motion(rng):
    robot = Robot(big_room(), Pose(10.0, -10.0, 0.0), rng, RobotConfig(actuation_noise=False))
    errs = []
    for _ in range(2_000):
        robot.pose = Pose(10.0, -10.0, 0.0)
        r = robot.step(Action.FORWARD)
        assert r.pose.x_m == pytest.approx(10.25)
        errs.append(np.array(r.odometry) - (0.25, 0.0, 0.0))
    mean = np.mean(errs, axis=0)
    assert mean[0] == pytest.approx(0.8448 * 0.00101 + 0.1552 * 0.00378, abs=2e-4)


def test_same_seed_same_motion():
    def run(seed):
        robot = Robot(big_room(), Pose(10.0, -10.0, 0.0), np.random.default_rng(seed))
        return [robot.step(a).pose for a in [Action.FORWARD, Action.LEFT, Action.FORWARD, Action.RIGHT]]

    assert run(3) == run(3) and run(3) != run(4)


def test_start_in_wall_is_refused(rng):
    with pytest.raises(ValueError, match="collides"):
        Robot(box_room(), Pose(0.0, 0.0, 0.0), rng)


def test_pose_compose_and_delta_are_inverse():
    a = Pose(1.0, 2.0, 30.0)
    b = a.compose(0.3, -0.1, 45.0)
    assert a.delta_to(b) == pytest.approx((0.3, -0.1, 45.0))
    assert wrap_deg(190.0) == pytest.approx(-170.0) and wrap_deg(-180.0) == pytest.approx(180.0)
