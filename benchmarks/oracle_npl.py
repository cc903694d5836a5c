"""NPL of the known-target oracle: how close the waypoint Option itself comes to the fewest possible actions.

The oracle sends the Option straight to the transmitter; in `full` mode the Option plans on SLAM's map (the
map is unknown), in `fast` mode on the true one. ``--slide both`` compares a robot that slides along walls on a
blocked move (Habitat-Sim's default) with one that stops at the contact.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from piprl.navigation.tasks import load_tasks
from piprl.world.maps import parse_map_range


def _episodes(task_id: str, mode: str, slide: bool, seeds: list[int]) -> list[tuple]:
    from piprl.agents.baselines import OracleAgent
    from piprl.experiments.evaluate import run_episode
    from piprl.experiments.parallel import one_core
    from piprl.navigation.envs import WinOptionEnv
    from piprl.navigation.simulator import SimConfig

    one_core()
    env = WinOptionEnv(task_id, mode=mode, config=dataclasses.replace(SimConfig(mode=mode), slide=slide))
    return [(task_id, env.task.target.link_state, s, e.success, e.actions, e.fewest_actions)
            for s in seeds for e in [run_episode(env, OracleAgent(), s)]]


def run(maps: str, mode: str, repeats: int, slide: bool, jobs: int) -> dict:
    tasks = [t.id for e in parse_map_range(maps) for t in load_tasks()[e.label].tasks()]
    with ProcessPoolExecutor(jobs) as pool:
        rows = [r for part in pool.map(_episodes, tasks, [mode] * len(tasks), [slide] * len(tasks),
                                       [list(range(repeats))] * len(tasks)) for r in part]
    out = {"maps": maps, "mode": mode, "repeats": repeats, "slide": slide,
           "found": sum(r[3] for r in rows), "episodes": len(rows),
           "at_horizon": sum(1 for r in rows if not r[3])}
    for c, name in ((1, "los"), (2, "nlos1"), (3, "nlos2")):
        npl = np.array([r[4] / max(r[5], 1) for r in rows if r[1] == c])
        out[f"{name}_npl_mean"] = round(float(npl.mean()), 3)
        out[f"{name}_npl_median"] = round(float(np.median(npl)), 3)
    worst = sorted(rows, key=lambda r: -r[4] / max(r[5], 1))[:5]
    print(f"{mode} mode, slide {'on' if slide else 'off'}: {out['found']}/{out['episodes']} found; NPL mean (median) "
          f"LOS {out['los_npl_mean']} ({out['los_npl_median']}), 1-NLOS {out['nlos1_npl_mean']} "
          f"({out['nlos1_npl_median']}), 2+-NLOS {out['nlos2_npl_mean']} ({out['nlos2_npl_median']}); worst "
          + ", ".join(f"{t} seed {s}: {a}/{f}" for t, _, s, _, a, f in worst))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--mode", choices=["full", "fast"], default="full")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--slide", choices=["on", "off", "both"], default="on")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    slides = {"on": [True], "off": [False], "both": [True, False]}[args.slide]
    print(json.dumps([run(args.maps, args.mode, args.repeats, s, args.jobs) for s in slides]))
