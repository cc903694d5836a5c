"""NPL of the known-target oracle: how close the waypoint Option itself comes to the fewest possible actions.

The oracle sends the Option straight to the transmitter; in `full` mode the Option plans on SLAM's map (the
map is unknown), in `fast` mode on the true one. ``--slide both`` compares a robot that slides along walls on a
blocked move (Habitat-Sim's default) with one that stops at the contact; ``--known-map both`` compares the unknown
building with one whose map the robot is given (``slam.known_map``: what is left is the Option and the pose
estimate, the difference is what exploring costs). Each ``--planner`` is one variant of the
planner's settings (``--planner unknown_speed=0.5,unknown_free_m=1.6``; default: the defaults), run side by side.
Besides the NPL it counts the actions by kind: forward moves, turns in place, blocked moves.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from piprl.navigation.tasks import load_tasks
from piprl.world.maps import parse_map_range


def _episodes(task_id: str, mode: str, slide: bool, seeds: list[int], planner: dict | None = None,
              known_map: bool = False) -> list[tuple]:
    from piprl.agents.baselines import OracleAgent
    from piprl.experiments.evaluate import run_episode
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv
    from piprl.navigation.simulator import SimConfig

    one_core()
    base = SimConfig(mode=mode)
    config = dataclasses.replace(base, slide=slide, planner=dataclasses.replace(base.planner, **(planner or {})),
                                 slam=dataclasses.replace(base.slam, known_map=known_map))
    env = WinOptionEnv(task_id, mode=mode, config=config)
    rows = []
    for s in seeds:
        e = run_episode(env, OracleAgent(), s)
        rows.append((task_id, env.task.target.link_state, s, e.success, e.actions, e.fewest_actions,
                     *_kinds(env.unwrapped.sim.path)))
    return rows


def _kinds(path: list) -> tuple[int, int, int]:
    """How many of the actions between consecutive true poses moved the robot, turned it in place, or neither
    (a blocked forward move)."""
    xy = np.array([(p.x_m, p.y_m) for p in path])
    heading = np.array([p.heading_deg for p in path])
    moved = np.hypot(*np.diff(xy, axis=0).T) >= 0.05
    turned = ~moved & (np.abs((np.diff(heading) + 180.0) % 360.0 - 180.0) > 1.0)
    return int(moved.sum()), int(turned.sum()), int((~moved & ~turned).sum())


def run(maps: str, mode: str, repeats: int, slide: bool, jobs: int, planner: dict | None = None,
        classes: tuple[int, ...] = (1, 2, 3), known_map: bool = False) -> dict:
    tasks = [t.id for e in parse_map_range(maps) for t in load_tasks()[e.label].tasks()
             if t.target.link_state in classes]
    n = len(tasks)
    with ProcessPoolExecutor(jobs) as pool:
        rows = [r for part in pool.map(_episodes, tasks, [mode] * n, [slide] * n, [list(range(repeats))] * n,
                                       [planner] * n, [known_map] * n) for r in part]
    out = {"maps": maps, "mode": mode, "repeats": repeats, "slide": slide, "known_map": known_map,
           "planner": planner or {},
           "found": sum(r[3] for r in rows), "episodes": len(rows),
           "at_horizon": sum(1 for r in rows if not r[3]),
           "forward": sum(r[6] for r in rows), "turns": sum(r[7] for r in rows), "blocked": sum(r[8] for r in rows),
           "fewest": sum(r[5] for r in rows)}
    for c, name in ((1, "los"), (2, "nlos1"), (3, "nlos2")):
        if c not in classes:
            continue
        npl = np.array([r[4] / max(r[5], 1) for r in rows if r[1] == c])
        out[f"{name}_npl_mean"] = round(float(npl.mean()), 3)
        out[f"{name}_npl_median"] = round(float(np.median(npl)), 3)
    worst = sorted(rows, key=lambda r: -r[4] / max(r[5], 1))[:5]
    worst = [r[:6] for r in worst]
    per_class = ", ".join(f"{label} {out[name + '_npl_mean']} ({out[name + '_npl_median']})"
                          for c, name, label in ((1, "los", "LOS"), (2, "nlos1", "1-NLOS"), (3, "nlos2", "2+-NLOS"))
                          if c in classes)
    variant = ", ".join(f"{k} {v}" for k, v in (planner or {}).items()) or "default planner"
    print(f"{mode} mode, slide {'on' if slide else 'off'}, map {'known' if known_map else 'unknown'}, {variant}: "
          f"{out['found']}/"
          f"{out['episodes']} found; NPL mean (median) {per_class}; actions {out['forward']} forward, "
          f"{out['turns']} turns, {out['blocked']} blocked (fewest possible {out['fewest']} in all); worst "
          + ", ".join(f"{t} seed {s}: {a}/{f}" for t, _, s, _, a, f in worst))
    return out


def _variant(text: str) -> dict:
    """``"unknown_speed=0.5,unknown_free_m=1.6"`` as PlannerConfig keyword arguments, read as
    ``--set planner.KEY=VALUE`` reads them (types, ranges and unknown keys are checked there)."""
    from piprl.experiments.settings import load_settings

    items = [item.strip() for item in text.split(",") if item.strip()]
    try:
        planner = load_settings(None, [f"planner.{item}" for item in items])[0].planner
    except ValueError as e:
        raise SystemExit(f"--planner: {e}") from None
    return {key: getattr(planner, key) for key in (item.partition("=")[0].strip() for item in items)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--maps", default="P-U")
    ap.add_argument("--mode", choices=["full", "fast"], default="full")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--slide", choices=["on", "off", "both"], default="on")
    ap.add_argument("--known-map", choices=["off", "on", "both"], default="off",
                    help="give the robot the building's map (slam.known_map); both: side by side")
    ap.add_argument("--planner", action="append", default=None, metavar="KEY=VALUE,...",
                    help="a variant of the planner settings (repeatable; an empty string is the defaults)")
    ap.add_argument("--classes", default="1,2,3", help="link-state classes of the targets: 1 LOS, 2 1-NLOS, 3 2+")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    choice = {"on": [True], "off": [False], "both": [True, False]}
    slides, known = choice[args.slide], choice[args.known_map][::-1]  # the unknown map first
    variants = [_variant(v) for v in (args.planner or [""])]
    classes = tuple(int(v) for v in args.classes.split(","))
    print(json.dumps([run(args.maps, args.mode, args.repeats, s, args.jobs, v, classes, k)
                      for s in slides for k in known for v in variants]))
