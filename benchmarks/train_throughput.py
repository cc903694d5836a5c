"""Training throughput: decisions, low-level actions and PPO transitions per second, one episode at a time
against a batch of episodes side by side, per agent (fast mode, the training protocol's).

Prints one line per configuration and, last, a JSON line with every median.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from piprl.agents.learner import Learner, LearnerConfig
from piprl.jobs import one_core
from piprl.navigation.envs import WinOptionEnv
from piprl.navigation.simulator import SimConfig


def measure(agent: str, envs: list[WinOptionEnv], episodes: int, seed: int) -> tuple[float, float, float]:
    """``(decisions/s, actions/s, transitions/s)`` for ``episodes`` episodes run ``len(envs)`` at a time."""
    learner = Learner(LearnerConfig(agent=agent, seed=seed))
    t0, decisions, actions, transitions = time.perf_counter(), 0, 0, 0
    slots: list = [None] * len(envs)
    started = done = 0
    while done < episodes:
        for i, env in enumerate(envs):
            if slots[i] is None and started < episodes:
                slots[i] = learner.begin(env, 1000 * seed + started)
                started += 1
        running = [i for i, s in enumerate(slots) if s is not None]
        for i, log in zip(running, learner.advance([slots[i] for i in running]), strict=True):
            if log is not None:
                slots[i], done = None, done + 1
                decisions += log.neural_decisions + log.symbolic_decisions
                actions += log.actions
                transitions += log.neural_decisions
    learner.update()  # the cost of learning from what was collected counts too
    dt = time.perf_counter() - t0
    return decisions / dt, actions / dt, transitions / dt


def run(task: str, episodes: int, repeats: int, horizon: int, batches: list[int]) -> dict:
    one_core()
    results = {}
    config = SimConfig(mode="fast", horizon=horizon)
    envs = [WinOptionEnv(task, mode="fast", config=config) for _ in range(max(batches))]
    for env in envs[1:]:
        env.sim.share_task_caches(envs[0].sim)
    measure("nprl", envs[:1], 1, seed=99)  # warm up: the radio map and distances load once
    for agent in ("piprl", "nprl"):
        for b in batches:
            runs = [measure(agent, envs[:b], episodes, seed=r) for r in range(repeats)]
            med = [statistics.median(x) for x in zip(*runs, strict=True)]
            results[f"{agent}_b{b}"] = dict(zip(("decisions_s", "actions_s", "transitions_s"), med, strict=True))
            print(f"{agent:>5} × {b}: median {med[0]:7.1f} decisions/s, {med[1]:7.1f} actions/s, "
                  f"{med[2]:6.1f} PPO transitions/s ({repeats} runs × {episodes} episodes, task {task}, "
                  f"horizon {horizon})", flush=True)
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--task", default="A7")
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--horizon", type=int, default=1000)
    p.add_argument("--batches", default="1,4", help="episodes side by side to compare, comma-separated")
    a = p.parse_args()
    print(json.dumps(run(a.task, a.episodes, a.repeats, a.horizon, [int(b) for b in a.batches.split(",")])))
