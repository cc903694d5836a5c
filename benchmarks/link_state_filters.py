"""The link-state estimate at an agent's decisions, against the true state there: raw, and through two filters.

Full mode, one agent's episodes on some maps. At the start and after every decision the classifier's estimate
(what the meta-program branches on) is set beside the radio map's true link state at the robot's true pose.
Besides the raw estimate's accuracy it prints that of two causal filters a perception module could add:
``confirm`` (a new state is taken only when two decisions in a row read it) and ``majority3`` (the most
frequent of the last three estimates, ties to the newest). The classifier's errors belong to places
(`benchmarks/reading_spread.py`); this asks whether the places along a path tell the errors apart. The last
line is JSON.

    python benchmarks/link_state_filters.py --agent piprl --maps P-U --repeats 2
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def _task(agent_name: str, task_id: str, seeds: list[int]) -> list[tuple[list[int], list[int]]]:
    """(estimates, true states) at the start and after each decision, per episode."""
    from piprl.agents.registry import make_agent
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv
    from piprl.radio.features import LINK_STATE

    one_core()
    env = WinOptionEnv(task_id, mode="full")
    agent = make_agent(agent_name)
    sim = env.unwrapped.sim

    def truth() -> int:
        return int(sim.radio_map.link_state_at(sim.robot.pose.x_m, sim.robot.pose.y_m))

    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        agent.reset(np.random.default_rng(seed + 7919))  # as piprl evaluate seeds its agents
        est, true, done = [int(obs[LINK_STATE])], [truth()], False
        while not done:
            obs, _, terminated, truncated, info = env.step(agent.act(obs, info)[0])
            est.append(int(obs[LINK_STATE]))
            true.append(truth())
            done = terminated or truncated
        out.append((est, true))
    return out


def confirm(est: list[int]) -> list[int]:
    """A new state only once two estimates in a row read it."""
    out, state, pending = [], est[0], None
    for e in est:
        if e == state:
            pending = None
        elif e == pending:
            state, pending = e, None
        else:
            pending = e
        out.append(state)
    return out


def majority3(est: list[int]) -> list[int]:
    """The most frequent of the last three estimates; ties go to the newest."""
    out = []
    for i in range(len(est)):
        window = est[max(0, i - 2):i + 1]
        counts = Counter(window)
        out.append(next(s for s in reversed(window) if counts[s] == max(counts.values())))
    return out


def main() -> None:
    from piprl.navigation.tasks import load_tasks, select_map_tasks

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", default="piprl")
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    tasks = [t.id for t in select_map_tasks(args.maps, load_tasks())]
    n = len(tasks)
    with ProcessPoolExecutor(args.jobs) as pool:
        episodes = [e for part in pool.map(_task, [args.agent] * n, tasks, [list(range(args.repeats))] * n)
                    for e in part]
    right, decisions, confusion = Counter(), 0, Counter()
    for est, true in episodes:
        decisions += len(est)
        confusion.update(zip(true, est, strict=True))
        for name, seen in (("raw", est), ("confirm", confirm(est)), ("majority3", majority3(est))):
            right[name] += sum(a == b for a, b in zip(seen, true, strict=True))
    out = {"agent": args.agent, "maps": args.maps, "repeats": args.repeats, "episodes": len(episodes),
           "decisions": decisions, **{f"{k}_accuracy": round(right[k] / decisions, 3) for k in right},
           "confusion_true_estimate": {f"{t}->{e}": c for (t, e), c in sorted(confusion.items())}}
    print(f"{args.agent} on {args.maps}, {len(episodes)} full-mode episodes, {decisions} decisions: accuracy raw "
          f"{out['raw_accuracy']:.3f}, confirm {out['confirm_accuracy']:.3f}, majority of 3 "
          f"{out['majority3_accuracy']:.3f}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
