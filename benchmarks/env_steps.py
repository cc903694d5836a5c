"""Environment speed: waypoint decisions and low-level steps per second, `fast` and `full` mode, one core.

Waypoint env: random angles from the task's start, an episode restarting when it ends; ``decisions_per_s`` is
the waypoint-env ``step`` rate (each runs the Option for several low-level actions, printed too). "cold" forgets
the Option outcomes fast mode remembers; "replayed" runs the same seeds again, as training revisits a start.
The last line is JSON. ``--set KEY=VALUE`` measures under other settings (``--set planner.window_growth=1.5``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Sequence

import numpy as np

from piprl.experiments.settings import load_settings
from piprl.jobs import one_core
from piprl.navigation.envs import WinLowLevelEnv, WinWaypointEnv


def waypoint_rate(env: WinWaypointEnv, seed: int, decisions: int, forget: bool) -> tuple[float, float]:
    """(decisions/s, low-level actions per decision) of random decisions from ``seed``."""
    if forget:
        env.sim._memo.clear()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t0, actions = time.perf_counter(), 0
    for _ in range(decisions):
        _, _, term, trunc, info = env.step(int(rng.integers(36)))
        actions += len(info["low_level_actions"])
        if term or trunc:
            env.reset(seed=seed)
    return decisions / (time.perf_counter() - t0), actions / decisions


def low_level_rate(env: WinLowLevelEnv, seed: int, steps: int) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.choice(3, p=[0.6, 0.2, 0.2])))
        if term or trunc:
            env.reset(seed=seed)
    return steps / (time.perf_counter() - t0)


def run(repeats: int, task: str, overrides: Sequence[str] = ()) -> dict:
    one_core()
    config, _ = load_settings(None, overrides)
    out: dict = {"task": task, "repeats": repeats, "settings": list(overrides)}
    for mode, decisions in (("fast", 200), ("full", 30)):
        way = WinWaypointEnv(task, mode=mode, config=config)
        waypoint_rate(way, 0, 5, forget=True)  # warm-up: radio map, tables, first field
        cold, replayed = [], []
        for seed in range(repeats):
            cold.append(waypoint_rate(way, seed, decisions, forget=True))
            if mode == "fast":  # the same decisions again: every Option is remembered
                replayed.append(waypoint_rate(way, seed, decisions, forget=False)[0])
        rate, per = statistics.median(r for r, _ in cold), statistics.mean(p for _, p in cold)
        out[f"{mode}_decisions_per_s"] = round(rate, 1)
        out[f"{mode}_actions_per_decision"] = round(per, 1)
        out[f"{mode}_actions_per_s"] = round(rate * per)
        line = f"{mode}: waypoint env {rate:,.0f} decisions/s (cold), {per:.1f} low-level actions each"
        if replayed:
            out["fast_replayed_decisions_per_s"] = round(statistics.median(replayed), 1)
            line += f"; {statistics.median(replayed):,.0f} decisions/s replayed"
        low = WinLowLevelEnv(task, mode=mode, config=config)
        low_level_rate(low, 0, 20)
        steps = statistics.median(low_level_rate(low, seed, 300) for seed in range(repeats))
        out[f"{mode}_low_level_steps_per_s"] = round(steps)
        print(f"{line}; low-level env {steps:,.0f} steps/s (medians of {repeats} runs, task {task})")
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--task", default="U1")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a setting (repeatable)")
    args = ap.parse_args()
    print(json.dumps(run(args.repeats, args.task, args.set)))
