"""Whether two versions of piprl run the same episodes: hashes of episodes that do not depend on a trained policy.

Three sets, each hashed over every episode's low-level actions (and, for evaluations, success and fewest actions):

- ``fast``: waypoint episodes of random decisions (a seeded uniform draw of the 36 angles at each decision) on
  every task of the task file in fast mode, one seed each;
- ``full``: the same on ``--full-tasks`` (default 14 tasks, 2 of each test map and 2 of A) in full mode;
- ``policy`` (with ``--policy``): a trained policy's evaluation of ``--policy-maps`` at ``--repeats`` repeats in
  full mode (the shipped PiPRL policy with ``--policy shipped``).

A refactoring that keeps behaviour prints the same hashes before and after. The last line is JSON.

    python benchmarks/episode_hashes.py --policy shipped --policy-maps T-U --repeats 20
"""

from __future__ import annotations

import argparse
import hashlib
import json

import numpy as np

from piprl.jobs import Backend, run_jobs

FULL_TASKS = "A1,A8,P2,P9,Q3,Q7,R4,R10,S5,S8,T1,T9,U6,U10"


def random_episode(task: str, mode: str, seed: int) -> list[str]:
    """The low-level actions of one episode whose every decision is a seeded uniform draw of an angle."""
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv

    one_core()
    env = WinOptionEnv(task, mode=mode)
    rng = np.random.default_rng([seed, 17])
    _, info = env.reset(seed=seed)
    actions, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step((0, int(rng.integers(36))))
        actions += info["low_level_actions"]
        done = terminated or truncated
    return actions


def _random_job(tasks: list[str], mode: str) -> list[tuple[str, list[str]]]:
    return [(t, random_episode(t, mode, 0)) for t in tasks]


def digest(rows) -> str:
    return hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()[:16]


def random_hash(tasks: list[str], mode: str, jobs: int) -> tuple[str, int]:
    chunks = [tasks[i::jobs * 4] for i in range(jobs * 4) if tasks[i::jobs * 4]]
    jobs_args = [(c, mode) for c in chunks]
    rows = sorted(r for _, part in run_jobs(_random_job, jobs_args, Backend(workers=jobs)) for r in part)
    return digest(rows), sum(len(a) for _, a in rows)


def policy_hash(policy: str, maps: str, repeats: int, jobs: int) -> tuple[str, int]:
    from piprl.agents.policy_agent import shipped_policy
    from piprl.experiments.evaluate import evaluate

    checkpoint = shipped_policy("piprl") if policy == "shipped" else policy
    episodes = evaluate("piprl", maps, repeats=repeats, mode="full", checkpoint=checkpoint,
                        backend=Backend(workers=jobs), progress=False)
    rows = sorted((e.task, e.seed, e.actions, e.success, e.fewest_actions) for e in episodes)
    return digest(rows), len(rows)


def main() -> None:
    from piprl.experiments.train import select_tasks

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full-tasks", default=FULL_TASKS)
    p.add_argument("--policy", help="a policy.pt to evaluate, or 'shipped' for the shipped PiPRL policy")
    p.add_argument("--policy-maps", default="T-U")
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args()
    out = {}
    out["fast"], fast_actions = random_hash(select_tasks("all"), "fast", args.jobs)
    print(f"fast: random decisions on every task, {fast_actions:,} actions: {out['fast']}")
    out["full"], full_actions = random_hash(select_tasks(args.full_tasks), "full", args.jobs)
    print(f"full: random decisions on {args.full_tasks}, {full_actions:,} actions: {out['full']}")
    if args.policy:
        out["policy"], n = policy_hash(args.policy, args.policy_maps, args.repeats, args.jobs)
        print(f"policy {args.policy} on {args.policy_maps}, {n} episodes: {out['policy']}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
