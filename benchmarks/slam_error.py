"""SLAM pose error after 300 noisy steps on Bowlus: raw or calibrated odometry, with or without scan matching
(medians over seeds)."""

from __future__ import annotations

import statistics

import numpy as np

from piprl.navigation.tasks import load_tasks
from piprl.perception.slam import Slam, SlamConfig, pose_error
from piprl.world import Action, DepthSensor, Robot, load_bundled


def run(seeds: int = 20, steps: int = 300) -> None:
    plan = load_bundled("Bowlus")
    start = load_tasks()["A"].start
    depth = DepthSensor(plan)
    variants = {"calibrated odometry": (True, False), "calibrated + scan matching": (True, True),
                "raw odometry": (False, False), "raw + scan matching": (False, True)}
    for label, (calibrated, matching) in variants.items():
        pos, head = [], []
        for seed in range(seeds):
            rng = np.random.default_rng(seed)
            robot = Robot(plan, start, rng)
            slam = Slam(plan, start, config=SlamConfig(calibrated_odometry=calibrated, scan_matching=matching))
            slam.integrate(start, depth.scan(robot.pose))
            for _ in range(steps):  # wander: forward until something is close ahead, then turn
                ahead = depth.scan(robot.pose)[40:51].min()
                a = Action.FORWARD if ahead > 0.5 else Action.LEFT
                if rng.random() < 0.1:
                    a = Action.RIGHT
                r = robot.step(a)
                slam.update(r.odometry, depth.scan(robot.pose), a)
            e = pose_error(slam.pose, robot.pose)
            pos.append(e[0])
            head.append(e[1])
        print(f"{label:<26} after {steps} steps: median position error {statistics.median(pos):.3f} m, "
              f"heading {statistics.median(head):.2f} deg ({seeds} seeds; worst {max(pos):.2f} m)")


if __name__ == "__main__":
    run()
