"""Where an agent's actions go: per kind of decision, and whether the link-state estimate it acted on was right.

Each decision's low-level actions are put down to what the agent said it did (``why``: "reverse AoA",
"explore", "neural policy", "neural policy (guided)" when the SNR prior replaced the network's sample, …), the
link-state estimate it decided on, and the true link state at the robot's true pose then. "misread" actions
are those taken on an estimate that differs from the truth. The last line is JSON.

    python benchmarks/where_actions_go.py --agents piprl,wan --classes 3 --repeats 3
    python benchmarks/where_actions_go.py --agents piprl --checkpoint runs/train/policy.pt --maps P,Q
"""

from __future__ import annotations

import argparse
import collections
import itertools
import json
from concurrent.futures import ProcessPoolExecutor

from piprl.navigation.tasks import load_tasks
from piprl.world.maps import parse_map_range

STATES = ("outage", "LOS", "1-NLOS", "2+-NLOS")


def _attribute(task_id: str, agent_name: str, checkpoint: str | None, mode: str, seeds: list[int]) -> dict:
    """Actions by ``(why, estimate, truth)`` over ``seeds`` of one task, with the episodes' totals."""
    from piprl.experiments.evaluate import make_agent, run_episode
    from piprl.experiments.parallel import one_core
    from piprl.navigation.envs import WinOptionEnv

    one_core()
    env = WinOptionEnv(task_id, mode=mode)
    agent = make_agent(agent_name, checkpoint)
    by: collections.Counter = collections.Counter()
    decisions: collections.Counter = collections.Counter()
    actions = fewest = found = 0
    for seed in seeds:
        record: list[dict] = []
        episode = run_episode(env, agent, seed, record=record)
        path = env.sim.path  # the true pose after each action, the start first
        for before, now in itertools.pairwise(record):
            start = path[before["actions"]]
            truth = int(env.sim.radio_map.link_state_at(start.x_m, start.y_m))
            by[(now["why"], before["link_state"], truth)] += now["actions"] - before["actions"]
            decisions[now["why"]] += 1
        actions, fewest, found = actions + episode.actions, fewest + episode.fewest_actions, found + episode.success
    return {"by": by, "decisions": decisions, "actions": actions, "fewest": fewest, "found": found,
            "episodes": len(seeds)}


def run(agents: list[str], checkpoint: str | None, maps: str, classes: set[int], mode: str, repeats: int,
        jobs: int) -> dict:
    tasks = [t.id for e in parse_map_range(maps) for t in load_tasks()[e.label].tasks()
             if t.target.link_state in classes]
    out: dict = {"maps": maps, "classes": sorted(classes), "mode": mode, "repeats": repeats, "agents": {}}
    with ProcessPoolExecutor(jobs) as pool:
        for name in agents:
            ck = checkpoint if name in ("piprl", "nprl") else None
            parts = list(pool.map(_attribute, tasks, [name] * len(tasks), [ck] * len(tasks), [mode] * len(tasks),
                                  [list(range(repeats))] * len(tasks)))
            by = sum((p["by"] for p in parts), collections.Counter())
            total, fewest = sum(p["actions"] for p in parts), sum(p["fewest"] for p in parts)
            found, episodes = sum(p["found"] for p in parts), sum(p["episodes"] for p in parts)
            decisions = sum((p["decisions"] for p in parts), collections.Counter())
            kinds = collections.Counter()
            for (why, _, _), n in by.items():
                kinds[why] += n
            misread = sum(n for (_, est, truth), n in by.items() if est != truth)
            print(f"{name}: {found}/{episodes} found, {total:,} actions for {fewest:,} fewest possible "
                  f"(pooled NPL {total / max(fewest, 1):.2f}); {misread / max(total, 1):.0%} on a misread link state")
            for why, n in kinds.most_common():
                wrong = sum(m for (w, est, truth), m in by.items() if w == why and est != truth)
                print(f"  {why:<28} {n:>7,} actions {n / max(total, 1):>4.0%} in {decisions[why]:>5,} decisions "
                      f"(misread: {wrong / max(n, 1):.0%})")
            for (why, est, truth), n in sorted(by.items(), key=lambda kv: -kv[1])[:6]:
                print(f"    {why} on {STATES[est]} where it is {STATES[truth]}: {n:,}")
            out["agents"][name] = {"found": found, "episodes": episodes, "actions": total, "fewest_actions": fewest,
                                   "misread_actions": misread, "actions_by_kind": dict(kinds.most_common()),
                                   "decisions_by_kind": dict(decisions.most_common())}
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agents", default="piprl,wan", help="comma-separated agent names (piprl evaluate's)")
    ap.add_argument("--checkpoint", help="a policy.pt for piprl/nprl (default: the shipped one)")
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--classes", default="3", help="link-state classes of the targets: 1 LOS, 2 1-NLOS, 3 2+-NLOS")
    ap.add_argument("--mode", default="full", choices=("full", "fast"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    classes = {int(c) for c in args.classes.split(",")}
    print(json.dumps(run(args.agents.split(","), args.checkpoint, args.maps, classes, args.mode, args.repeats,
                         args.jobs)))
