"""Where an agent's actions go: per kind of decision, and whether the link-state estimate it acted on was right.

Each decision's low-level actions are put down to what the agent said it did (``why``: "reverse AoA",
"explore", "neural policy", "neural policy (guided)" when the SNR prior replaced the network's sample, …), the
link-state estimate it decided on, and the true link state at the robot's true pose then. "misread" actions
are those taken on an estimate that differs from the truth.

For the neural policy's decisions made where a path was heard it also puts the network's choice beside reverse
AoA's in the same state: how far the network's heading lies from the strongest path's AoA, and the cost c (the
geodesic distance from the waypoint to the transmitter, the reward's) of the network's waypoint against that of
reverse AoA's from the same pose estimate (``min(D, aoa_clearance)`` along the AoA). The last line is JSON.

    python benchmarks/where_actions_go.py --agents piprl,wan --classes 3 --repeats 3
    python benchmarks/where_actions_go.py --agents piprl --checkpoint runs/train/policy.pt --maps P,Q
    python benchmarks/where_actions_go.py --agents piprl --config wan --classes 0,3 \
        --checkpoint results/reproduce/train/piprl/policy.pt

``--config`` (a settings file or a radio world) and ``--set`` run the episodes under other settings, on the task
set made under their radio where one ships.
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


def _attribute(task, agent_name: str, checkpoint: str | None, config, seeds: list[int]) -> dict:
    """Actions by ``(why, estimate, truth)`` over ``seeds`` of one task, with the episodes' totals."""
    import math

    from piprl.agents.registry import make_agent
    from piprl.experiments.evaluate import run_episode
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv, wall_reach_m
    from piprl.world.robot import wrap_deg

    one_core()
    env = WinOptionEnv(task, config=config)
    agent = make_agent(agent_name, checkpoint)
    by: collections.Counter = collections.Counter()
    decisions: collections.Counter = collections.Counter()
    actions = fewest = found = 0
    against: list[tuple[float, float, float]] = []  # neural decisions: (|heading − AoA| deg, c neural, c reverse AoA)
    for seed in seeds:
        record: list[dict] = []
        episode = run_episode(env, agent, seed, record=record)
        path = env.sim.path  # the true pose after each action, the start first
        for before, now in itertools.pairwise(record):
            start = path[before["actions"]]
            truth = int(env.sim.radio_map.link_state_at(start.x_m, start.y_m))
            by[(now["why"], before["link_state"], truth)] += now["actions"] - before["actions"]
            decisions[now["why"]] += 1
            if now["why"].startswith("neural policy") and now["aoa_deg"] is not None:
                (x, y), (wx, wy), aoa = now["from"], now["waypoint"], now["aoa_deg"]
                # reverse AoA's own rule: min(D, aoa_clearance), the whole D where no step is free (it then hands
                # the decision to the network; the comparison keeps its D)
                reach = wall_reach_m(now["aoa_clearance_m"], 2.5)
                back = (x + reach * math.cos(math.radians(aoa)), y + reach * math.sin(math.radians(aoa)))
                against.append((abs(float(wrap_deg(math.degrees(math.atan2(wy - y, wx - x)) - aoa))),
                                env.sim.distance_to_target_m(wx, wy), env.sim.distance_to_target_m(*back)))
        actions, fewest, found = actions + episode.actions, fewest + episode.fewest_actions, found + episode.success
    return {"by": by, "decisions": decisions, "actions": actions, "fewest": fewest, "found": found,
            "episodes": len(seeds), "against": against}


def against_reverse_aoa(rows: list[tuple[float, float, float]]) -> dict:
    """The neural policy's decisions where a path was heard, against reverse AoA's in the same states."""
    import numpy as np

    if not rows:
        return {"decisions": 0}
    gap, mine, back = (np.array(c) for c in zip(*rows, strict=True))
    return {"decisions": len(rows), "heading_from_aoa_median_deg": round(float(np.median(gap)), 1),
            "within_20_deg": round(float(np.mean(gap <= 20)), 3),
            "cost_m_mean": round(float(mine.mean()), 2), "reverse_aoa_cost_m_mean": round(float(back.mean()), 2),
            "closer_than_reverse_aoa": round(float(np.mean(mine < back - 0.05)), 3),
            "farther_than_reverse_aoa": round(float(np.mean(mine > back + 0.05)), 3)}


def run(agents: list[str], checkpoint: str | None, maps: str, classes: set[int], mode: str, repeats: int,
        jobs: int, config=None) -> dict:
    """``classes``: the targets' link states at the start as the task set holds them (0: silent there)."""
    import dataclasses

    from piprl.navigation.simulator import SimConfig

    config = dataclasses.replace(config or SimConfig(), mode=mode)
    tasks = [t for e in parse_map_range(maps) for t in load_tasks(None, config.radio)[e.label].tasks()
             if t.target.link_state in classes]
    out: dict = {"maps": maps, "classes": sorted(classes), "mode": mode, "repeats": repeats, "agents": {}}
    with ProcessPoolExecutor(jobs) as pool:
        for name in agents:
            ck = checkpoint if name in ("piprl", "nprl") else None
            parts = list(pool.map(_attribute, tasks, [name] * len(tasks), [ck] * len(tasks), [config] * len(tasks),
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
            vs = against_reverse_aoa([r for p in parts for r in p["against"]])
            if vs["decisions"]:
                print(f"  neural decisions with a path heard: {vs['decisions']:,}; heading "
                      f"{vs['heading_from_aoa_median_deg']}° from the AoA (median), {vs['within_20_deg']:.0%} within "
                      f"20°; waypoint cost {vs['cost_m_mean']} m against reverse AoA's "
                      f"{vs['reverse_aoa_cost_m_mean']} m (closer {vs['closer_than_reverse_aoa']:.0%}, farther "
                      f"{vs['farther_than_reverse_aoa']:.0%})")
            out["agents"][name] = {"found": found, "episodes": episodes, "actions": total, "fewest_actions": fewest,
                                   "misread_actions": misread, "actions_by_kind": dict(kinds.most_common()),
                                   "decisions_by_kind": dict(decisions.most_common()),
                                   "neural_against_reverse_aoa": vs}
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agents", default="piprl,wan", help="comma-separated agent names (piprl evaluate's)")
    ap.add_argument("--checkpoint", help="a policy.pt for piprl/nprl (default: the shipped one)")
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--classes", default="3", help="link-state classes of the targets: 1 LOS, 2 1-NLOS, 3 2+-NLOS, "
                                                   "0 silent at the start")
    ap.add_argument("--mode", default="full", choices=("full", "fast"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--config", default=None, help="a settings file or a radio world (physical, wan)")
    ap.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE")
    args = ap.parse_args()
    from piprl.experiments.settings import load_settings

    classes = {int(c) for c in args.classes.split(",")}
    print(json.dumps(run(args.agents.split(","), args.checkpoint, args.maps, classes, args.mode, args.repeats,
                         args.jobs, load_settings(args.config, args.settings)[0])))
