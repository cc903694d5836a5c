"""Evaluation speed: full-mode episodes of one agent on higher-order targets, seconds per episode, one core.

The targets and seeds are fixed, so two versions of piprl run the same episodes (the actions are printed to
check it). The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from piprl.agents.registry import make_agent
from piprl.experiments.evaluate import run_episode
from piprl.jobs import one_core
from piprl.navigation.envs import WinOptionEnv


def run(agent_name: str, tasks: list[str], seeds: list[int], repeats: int) -> dict:
    one_core()
    totals, actions = [], 0
    for _ in range(repeats):
        t0, actions = time.perf_counter(), 0
        for task in tasks:
            env = WinOptionEnv(task, mode="full")
            agent = make_agent(agent_name, None)
            for seed in seeds:
                actions += run_episode(env, agent, seed).actions
        totals.append(time.perf_counter() - t0)
    episodes = len(tasks) * len(seeds)
    per = statistics.median(totals) / episodes
    print(f"{agent_name}: {episodes} full-mode episodes, {actions:,} actions; median {per:.2f} s per episode "
          f"over {repeats} runs ({', '.join(f'{t:.1f}' for t in totals)} s)")
    return {"agent": agent_name, "episodes": episodes, "actions": actions, "seconds_per_episode": round(per, 3)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--agent", default="wan", help="an agent `piprl evaluate` knows (default: wan)")
    ap.add_argument("--tasks", default="U7,R10,P8,Q8,T7")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(json.dumps(run(args.agent, args.tasks.split(","), [int(s) for s in args.seeds.split(",")], args.repeats)))
