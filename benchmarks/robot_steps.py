"""Robot steps per second on Bowlus: one noisy action (collision-checked) plus one depth scan."""

from __future__ import annotations

import statistics
import time

import numpy as np

from piprl.world import Action, DepthSensor, Pose, Robot, load_bundled


def run(steps: int = 2000, repeats: int = 7) -> None:
    plan = load_bundled("Bowlus")
    sensor = DepthSensor(plan)
    rates = []
    for seed in range(repeats):
        rng = np.random.default_rng(seed)
        robot = Robot(plan, Pose(10.2, -6.45, 0.0), rng)
        actions = rng.choice([Action.FORWARD, Action.LEFT, Action.RIGHT], size=steps, p=[0.6, 0.2, 0.2])
        t0 = time.perf_counter()
        for a in actions:
            robot.step(a)
            sensor.scan(robot.pose)
        rates.append(steps / (time.perf_counter() - t0))
    print(f"robot step + depth scan (91 rays, 3.2 m): median {statistics.median(rates):,.0f} steps/s "
          f"over {repeats} runs of {steps} steps (min {min(rates):,.0f}, max {max(rates):,.0f})")


if __name__ == "__main__":
    run()
