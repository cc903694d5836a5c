"""Training throughput: environment steps (low-level actions) and PPO transitions per second, per mode and agent."""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from piprl.agents.learner import Learner, LearnerConfig
from piprl.navigation.envs import WinWaypointEnv
from piprl.navigation.simulator import SimConfig


def run(task: str = "U7", episodes: int = 6, repeats: int = 3, horizon: int = 400) -> None:
    torch.set_num_threads(1)
    for mode in ("fast", "full"):
        env = WinWaypointEnv(task, mode=mode, config=SimConfig(mode=mode, horizon=horizon))
        for agent in ("piprl", "nprl"):
            steps_s, trans_s = [], []
            for r in range(repeats):
                learner = Learner(LearnerConfig(agent=agent, seed=r))
                t0, actions, transitions = time.perf_counter(), 0, 0
                for e in range(episodes):
                    log = learner.run_episode(env, 1000 * r + e)
                    actions += log.actions
                    transitions += log.neural_decisions
                learner.update()  # the cost of learning from what was collected counts too
                dt = time.perf_counter() - t0
                steps_s.append(actions / dt)
                trans_s.append(transitions / dt)
            print(f"{mode:>4} {agent:>5}: median {statistics.median(steps_s):7.1f} env steps/s, "
                  f"{statistics.median(trans_s):5.2f} PPO transitions/s ({repeats} runs × {episodes} episodes, "
                  f"task {task}, horizon {horizon})", flush=True)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--task", default="U7")
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--horizon", type=int, default=400)
    a = p.parse_args()
    run(a.task, a.episodes, a.repeats, a.horizon)
