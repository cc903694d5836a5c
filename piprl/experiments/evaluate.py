"""Evaluation runs: every target of the chosen maps, repeated, in parallel; NPL tables as Markdown, CSV and JSON."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from piprl.navigation.envs import WinOptionEnv
from piprl.navigation.simulator import Mode, SimConfig
from piprl.navigation.tasks import Task, load_tasks
from piprl.radio.classifier import CLASS_NAMES
from piprl.radio.features import LINK_STATE
from piprl.world.maps import parse_map_range


def make_agent(name: str, checkpoint: str | Path | None = None):
    """An agent by name: ``piprl`` or ``nprl`` (the shipped policy, or ``checkpoint``), ``wan`` (as its code
    runs it), ``wan-arrival`` (goals re-set at each Option's end), ``vslam`` or ``oracle``."""
    from piprl.agents.baselines import OracleAgent, VSlamAgent, WanAgent, WanConfig
    from piprl.agents.policy_agent import PolicyAgent, shipped_policy

    agents: dict[str, Callable] = {"wan": WanAgent, "wan-arrival": lambda: WanAgent(WanConfig(replan_actions=None)),
                                   "vslam": VSlamAgent, "oracle": OracleAgent,
                                   "piprl": lambda: PolicyAgent(checkpoint or shipped_policy("piprl")),
                                   "nprl": lambda: PolicyAgent(checkpoint or shipped_policy("nprl"))}
    if name not in agents:
        raise KeyError(f"unknown agent {name!r}; choose one of {', '.join(agents)}")
    if checkpoint is not None and name not in ("piprl", "nprl"):
        raise ValueError(f"--checkpoint is for trained agents (piprl, nprl), not {name}")
    return agents[name]()


@dataclass(frozen=True)
class Episode:
    """One evaluation episode; ``npl`` counts a failure with the horizon.

    ``oracle_actions`` is what the known-target oracle took on the same task and seed (failure: the horizon)
    and ``oracle_npl`` the agent's actions over it: NPL against a floor that drives the same Option, where
    ``npl`` divides by the fewest actions of an ideal robot on the known map.
    """

    task: str
    map: str
    link_state: int
    seed: int
    success: bool
    actions: int
    fewest_actions: int
    npl: float
    seconds: float
    oracle_actions: int | None = None
    oracle_npl: float | None = None


def run_episode(env: WinOptionEnv, agent, seed: int, record: list | None = None) -> Episode:
    """Run one episode to success or the horizon; ``record`` collects each decision's action, reason, link-state
    estimate, starting pose estimate and the actions taken so far."""
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed, options=dict(getattr(agent, "reset_options", None) or {}))
    agent.reset(np.random.default_rng(seed + 7919))
    done = False
    while not done:
        action, why = agent.act(obs, info)
        x, y, _ = info["program_state"]["pose_estimate"]
        obs, _, terminated, truncated, info = env.step(action)
        if record is not None:
            record.append({"waypoint": info["waypoint_xy_m"], "why": why, "link_state": int(obs[LINK_STATE]),
                           "from": (float(x), float(y)), "actions": info["actions"]})
        done = terminated or truncated
    t = env.task
    taken = int(info["actions"]) if info["success"] else env.sim.config.horizon
    return Episode(t.id, t.label, t.target.link_state, seed, bool(info["success"]), taken,
                   int(info["fewest_actions"]), float(info["npl"]), time.perf_counter() - t0)


def with_oracle(episode: Episode, oracle: Episode) -> Episode:
    """``episode`` with the oracle's actions on the same task and seed, and the NPL against them."""
    return dataclasses.replace(episode, oracle_actions=oracle.actions,
                               oracle_npl=round(episode.actions / max(oracle.actions, 1), 4))


def _run_task(agent_name: str, task: Task, seeds: list[int], mode: Mode, cache_dir: str | None,
              checkpoint: str | None = None) -> list[Episode]:
    import torch

    from piprl.agents.baselines import OracleAgent

    torch.set_num_threads(1)  # one process per core
    env = WinOptionEnv(task, mode=mode, cache_dir=cache_dir, config=SimConfig(mode=mode))
    agent = make_agent(agent_name, checkpoint)
    out = []
    for s in seeds:
        episode = run_episode(env, agent, s)
        oracle = episode if agent_name == "oracle" else run_episode(env, OracleAgent(), s)
        out.append(with_oracle(episode, oracle))
    return out


def evaluate(agent: str, maps: str, repeats: int = 20, mode: Mode = "full", seed: int = 0,
             processes: int | None = None, cache_dir: Path | None = None,
             checkpoint: str | Path | None = None) -> list[Episode]:
    """Every target of ``maps`` × ``repeats`` episodes (seeds ``seed … seed + repeats - 1``), in parallel."""
    make_agent(agent, checkpoint)  # fail here, before any worker starts, if the agent cannot be made
    ck = str(checkpoint) if checkpoint else None
    all_tasks = load_tasks()
    tasks = [t for e in parse_map_range(maps) for t in all_tasks[e.label].tasks()]
    seeds = list(range(seed, seed + repeats))
    workers = processes or min(len(tasks), os.cpu_count() or 1)
    out: list[Episode] = []
    with tqdm(total=len(tasks) * repeats, unit="episode", desc=f"{agent} on {maps}") as bar:
        if workers == 1:
            for t in tasks:
                out += _run_task(agent, t, seeds, mode, str(cache_dir) if cache_dir else None, ck)
                bar.update(repeats)
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(_run_task, agent, t, seeds, mode, str(cache_dir) if cache_dir else None, ck)
                           for t in tasks]
                for f in as_completed(futures):
                    out += f.result()
                    bar.update(repeats)
    return sorted(out, key=lambda e: (e.map, int(e.task[1:]), e.seed))


def summarise(episodes: list[Episode]) -> list[dict]:
    """Per map and link-state class: NPL mean ± std, success rate, episodes."""
    rows = []
    for m in sorted({e.map for e in episodes}):
        for c in (1, 2, 3):
            sel = [e for e in episodes if e.map == m and e.link_state == c]
            if sel:
                v = np.array([e.npl for e in sel])
                row = {"map": m, "class": CLASS_NAMES[c], "npl_mean": round(float(v.mean()), 3),
                       "npl_std": round(float(v.std()), 3),
                       "success_rate": round(float(np.mean([e.success for e in sel])), 3), "episodes": len(sel)}
                o = np.array([e.oracle_npl for e in sel if e.oracle_npl is not None])
                if len(o):
                    row.update(oracle_npl_mean=round(float(o.mean()), 3), oracle_npl_std=round(float(o.std()), 3))
                rows.append(row)
    return rows


def write_reports(episodes: list[Episode], out_dir: Path, config: dict) -> dict[str, Path]:
    """``npl.md`` (the table), ``episodes.csv`` and ``npl.json`` (table, episodes, configuration, seeds)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = summarise(episodes)
    maps = sorted({r["map"] for r in rows})
    lines = [f"# NPL of {config['agent']} ({config['mode']} mode, {config['repeats']} repeats per target)", "",
             "| map | " + " | ".join(f"{c} NPL" for c in CLASS_NAMES[1:]) + " | success |",
             "|---|" + "---|" * 4]
    for m in maps:
        cells = []
        for c in CLASS_NAMES[1:]:
            r = next((r for r in rows if r["map"] == m and r["class"] == c), None)
            cells.append(f"{r['npl_mean']:.2f} ± {r['npl_std']:.2f}" if r else "-")
        sel = [e for e in episodes if e.map == m]
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {np.mean([e.success for e in sel]):.0%} |")
    if any("oracle_npl_mean" in r for r in rows):
        lines += ["", "Against the known-target oracle on the same tasks and seeds (actions / oracle's actions):", "",
                  "| map | " + " | ".join(f"{c} / oracle" for c in CLASS_NAMES[1:]) + " |", "|---|" + "---|" * 3]
        for m in maps:
            cells = []
            for c in CLASS_NAMES[1:]:
                r = next((r for r in rows if r["map"] == m and r["class"] == c and "oracle_npl_mean" in r), None)
                cells.append(f"{r['oracle_npl_mean']:.2f} ± {r['oracle_npl_std']:.2f}" if r else "-")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    paths = {"md": out_dir / "npl.md", "csv": out_dir / "episodes.csv", "json": out_dir / "npl.json"}
    paths["md"].write_text("\n".join(lines) + "\n")
    with open(paths["csv"], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[fl.name for fl in dataclasses.fields(Episode)])
        w.writeheader()
        for e in episodes:
            w.writerow(dataclasses.asdict(e))
    paths["json"].write_text(json.dumps({"config": config, "summary": rows,
                                         "episodes": [dataclasses.asdict(e) for e in episodes]}, indent=1))
    return paths
