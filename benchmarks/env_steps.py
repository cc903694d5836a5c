"""Environment speed: low-level steps per second of the WIN environments in `full` and `fast` mode."""

from __future__ import annotations

import statistics
import time

import numpy as np

from piprl.navigation.envs import WinLowLevelEnv, WinWaypointEnv


def run(repeats: int = 5, steps: int = 300, task: str = "U1") -> None:
    for mode in ("fast", "full"):
        low = WinLowLevelEnv(task, mode=mode)
        rates = []
        for seed in range(repeats):
            rng = np.random.default_rng(seed)
            low.reset(seed=seed)
            t0 = time.perf_counter()
            for _ in range(steps):
                _, _, term, trunc, _ = low.step(int(rng.choice(3, p=[0.6, 0.2, 0.2])))
                if term or trunc:
                    low.reset(seed=seed)
            rates.append(steps / (time.perf_counter() - t0))
        way = WinWaypointEnv(task, mode=mode)
        wrates = []
        for seed in range(repeats):
            rng = np.random.default_rng(seed)
            way.reset(seed=seed)
            t0, actions = time.perf_counter(), 0
            for _ in range(20):
                _, _, term, trunc, info = way.step(int(rng.integers(36)))
                actions += len(info["low_level_actions"])
                if term or trunc:
                    way.reset(seed=seed)
            wrates.append(actions / (time.perf_counter() - t0))
        print(f"{mode}: low-level env median {statistics.median(rates):,.0f} steps/s; waypoint env median "
              f"{statistics.median(wrates):,.0f} low-level actions/s ({repeats} runs, task {task})")


if __name__ == "__main__":
    run()
