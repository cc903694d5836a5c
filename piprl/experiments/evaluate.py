"""Evaluation runs: every target of the chosen maps, repeated, in parallel; NPL tables as Markdown, CSV and JSON."""

from __future__ import annotations

import csv
import dataclasses
import fcntl
import json
import math
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from piprl.agents.registry import make_agent
from piprl.errors import BadValue
from piprl.experiments.protocol import EvaluateConfig, check_seeds  # noqa: F401 - part of this module's API
from piprl.jobs import Backend, one_core, run_jobs
from piprl.navigation.envs import WinOptionEnv
from piprl.navigation.simulator import Mode, SimConfig
from piprl.navigation.tasks import (
    Task,
    check_task_radio,
    fingerprint_clashes,
    id_list,
    load_tasks,
    select_map_tasks,
    split_task_id,
)
from piprl.radio.features import AOA, LINK_STATE, MISSING_SNR_DB, PATH_SNR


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

    @classmethod
    def checked(cls, d: dict) -> Episode:
        """An episode from a stored record, every field's type and range checked (``ValueError`` otherwise): a
        store is input when a run resumes or is compared."""
        names = {f.name for f in dataclasses.fields(cls)}
        if not isinstance(d, dict) or set(d) - names or {"task", "map", "link_state", "seed", "success", "actions",
                                                          "fewest_actions", "npl", "seconds"} - set(d):
            raise ValueError("not an episode record")

        def whole(v, optional=False):
            return (optional and v is None) or (isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**31)

        def number(v, optional=False):
            return (optional and v is None) or (isinstance(v, int | float) and not isinstance(v, bool)
                                                and math.isfinite(v) and v >= 0)

        ok = (isinstance(d["task"], str) and isinstance(d["map"], str) and len(d["task"]) <= 100
              and len(d["map"]) <= 100 and d["link_state"] in (0, 1, 2, 3) and whole(d["link_state"])
              and whole(d["seed"]) and isinstance(d["success"], bool) and whole(d["actions"])
              and whole(d["fewest_actions"]) and number(d["npl"]) and number(d["seconds"])
              and whole(d.get("oracle_actions"), True) and number(d.get("oracle_npl"), True))
        if not ok:
            raise ValueError("an episode record with a field of the wrong type or out of range")
        return cls(**d)


def run_episode(env: WinOptionEnv, agent, seed: int, record: list | None = None,
                frames: list | None = None) -> Episode:
    """Run one episode to success or the horizon; ``record`` collects the start (``waypoint`` None, the link-state
    estimate at action 0), then each decision's waypoint, reason, link-state estimate after it, starting pose
    estimate, the strongest path's AoA it was made on (``aoa_deg``, None when no path was heard) and the actions
    taken so far; ``frames`` the environment's ``render()`` at the start and after each decision."""
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed, options=dict(getattr(agent, "reset_options", None) or {}))
    agent.reset(np.random.default_rng(seed + 7919))
    if record is not None:
        x, y, _ = info["program_state"]["pose_estimate"]
        record.append({"waypoint": None, "why": "start", "link_state": int(obs[LINK_STATE]),
                       "from": (float(x), float(y)), "actions": 0})
    if frames is not None:
        frames.append(env.render())
    done = False
    while not done:
        action, why = agent.act(obs, info)
        x, y, _ = info["program_state"]["pose_estimate"]
        aoa = float(obs[AOA][0]) if obs[PATH_SNR][0] > MISSING_SNR_DB else None
        clearance = float(info["program_state"]["aoa_clearance"]) if aoa is not None else None
        obs, _, terminated, truncated, info = env.step(action)
        if record is not None:
            record.append({"waypoint": info["waypoint_xy_m"], "why": why, "link_state": int(obs[LINK_STATE]),
                           "from": (float(x), float(y)), "aoa_deg": aoa, "aoa_clearance_m": clearance,
                           "actions": info["actions"]})
        done = terminated or truncated
        if frames is not None:
            frames.append(env.render())
    t = env.task
    taken = int(info["actions"]) if info["success"] else env.sim.config.horizon
    return Episode(t.id, t.label, t.target.link_state, seed, bool(info["success"]), taken,
                   int(info["fewest_actions"]), float(info["npl"]), time.perf_counter() - t0)


def with_oracle(episode: Episode, oracle_actions: int) -> Episode:
    """``episode`` with the oracle's actions on the same task and seed, and the NPL against them."""
    return dataclasses.replace(episode, oracle_actions=int(oracle_actions),
                               oracle_npl=round(episode.actions / max(int(oracle_actions), 1), 4))


def _run_task(agent_name: str, task: Task, seeds: list[int], config: SimConfig, cache_dir: str | None,
              checkpoint: str | None = None, oracle_actions: dict[int, int] | None = None) -> list[Episode]:
    """One task's episodes, each with the oracle's actions on the same seed (run here unless given)."""
    from piprl.agents.baselines import OracleAgent

    one_core()
    env = WinOptionEnv(task, cache_dir=cache_dir, config=config)
    agent = make_agent(agent_name, checkpoint)
    known = oracle_actions or {}
    out = []
    for s in seeds:
        episode = run_episode(env, agent, s)
        if agent_name == "oracle":
            oracle = episode.actions
        elif s in known:
            oracle = known[s]
        else:
            oracle = run_episode(env, OracleAgent(), s).actions
        out.append(with_oracle(episode, oracle))
    return out


def evaluation_stamp(agent: str, mode: str, checkpoint: str | Path | None, config: SimConfig | None = None) -> dict:
    """What an evaluation folder's ``run.json`` says of its episodes: agent, mode, policy, and the settings that
    differ from the defaults."""
    from piprl.experiments.settings import changed_settings

    return {"agent": agent, "mode": mode, "checkpoint": str(Path(checkpoint).resolve()) if checkpoint else None,
            "settings": changed_settings(config or SimConfig(), ignore=("mode",))}


def read_evaluation_stamp(folder: Path) -> dict:
    """An evaluation folder's ``run.json``; a folder from before settings files holds the defaults, and one from
    before a setting that changed episodes ran under its old value (:data:`~piprl.experiments.settings.INTRODUCED`)."""
    from piprl.experiments.settings import stored_changes
    from piprl.files import InputFileError, read_json

    doc = read_json(folder / "run.json", max_bytes=1024 * 1024)
    if not (isinstance(doc, dict) and isinstance(doc.get("agent"), str) and isinstance(doc.get("mode"), str)
            and isinstance(doc.get("checkpoint"), str | type(None)) and isinstance(doc.get("settings", []), list)
            and all(isinstance(c, str) for c in doc.get("settings", []))):
        raise InputFileError(folder / "run.json", "not the run.json of a piprl evaluation (agent, mode, checkpoint, "
                                                  "settings)")
    tasks = doc.get("tasks", {})
    if not (isinstance(tasks, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in tasks.items())):
        raise InputFileError(folder / "run.json", "'tasks' must map task ids to their fingerprints")
    held = {"settings": [], **doc}
    return {**held, "settings": stored_changes(folder, held["settings"])}


def task_fingerprints(folder: Path, held: dict | None, tasks: list[Task], episodes: list[Episode] = ()
                      ) -> dict[str, str]:
    """The fingerprints (:attr:`Task.fingerprint`) of the tasks a folder's episodes ran, by task id: those its
    ``run.json`` holds (``held``) and ``tasks``'. Refuses a task whose id the folder holds for another task (it
    ran another task set): by fingerprint, or, for a ``run.json`` from before fingerprints, by the class of its
    ``episodes``."""
    known = dict((held or {}).get("tasks", {}))
    clash = fingerprint_clashes(known, tasks)
    if held is not None and "tasks" not in held:  # its episodes say which class each of their targets had
        classes = {t.id: t.target.link_state for t in tasks}
        clash += sorted({e.task for e in episodes if classes.get(e.task, e.link_state) != e.link_state})
    if clash:
        raise BadValue(f"{folder} holds episodes of other targets under the ids {id_list(clash)}: it was evaluated "
                       "on another task set; give that set with --tasks, or evaluate into another --out")
    return {**known, **{t.id: t.fingerprint for t in tasks}}


def evaluation_folder(out: Path, agent: str, mode: str, checkpoint: str | Path | None,
                      config: SimConfig | None = None, tasks: list[Task] = ()) -> Path:
    """The episode store of an evaluation folder (``out/episodes.jsonl``), after checking that the folder holds
    episodes of this agent, mode, policy and settings only (``out/run.json``, :func:`evaluation_stamp`;
    ``out/settings.yaml`` holds every setting), and of ``tasks`` where it holds their ids
    (:func:`task_fingerprints`; ``run.json`` keeps them)."""
    from piprl.experiments.settings import write_settings

    if out.exists() and not out.is_dir():  # find out now, not after every episode has run
        raise BadValue(f"--out {out} is a file; give a folder for the reports")
    config = dataclasses.replace(config or SimConfig(), mode=mode)
    who = evaluation_stamp(agent, mode, checkpoint, config)
    unattributed = [n for n in ("episodes.jsonl", "episodes.csv", "npl.json") if (out / n).exists()]
    if unattributed and not (out / "run.json").exists():
        raise BadValue(f"{out} holds episodes ({', '.join(unattributed)}) but no run.json saying whose and under "
                         "which settings; evaluate into another --out")
    held = read_evaluation_stamp(out) if (out / "run.json").exists() else None
    if held is not None:
        if {k: v for k, v in held.items() if k != "tasks"} != who:
            other = f", settings {', '.join(held['settings']) or 'the defaults'}" if held["settings"] != \
                who["settings"] else ""
            policy = f"policy {held['checkpoint']}" if held.get("checkpoint") else "the shipped policy or none"
            same = ""
            if other:  # say how to continue it: its settings, each as the option that gives it
                same = ", or continue it " + (" ".join(f"--set {c}" for c in held["settings"]) if held["settings"]
                                              else "without --set and --config")
            raise BadValue(f"{out} holds episodes of {held.get('agent')} ({held.get('mode')} mode, {policy}"
                             f"{other}); evaluate into another --out{same}")
    stored = read_store(out / "episodes.jsonl")  # a store that cannot be read fails before the folder is stamped
    fingerprints = task_fingerprints(out, held, list(tasks), stored)
    if fingerprints:
        who["tasks"] = fingerprints
    write_settings(config, out)  # before run.json: a folder with run.json and no settings.yaml is from before both
    (out / "run.json").write_text(json.dumps(who, indent=1) + "\n")  # names now what the old settings.yaml lacked
    return out / "episodes.jsonl"


@contextmanager
def sole_writer(store: Path | None):
    """Hold ``store``'s folder for this process (an advisory lock on ``.lock`` beside it), or fail at once
    naming the process that holds it."""
    if store is None:
        yield
        return
    store.parent.mkdir(parents=True, exist_ok=True)
    with open(store.parent / ".lock", "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise BadValue(f"{store.parent} is being written by {holder}; wait for it, or evaluate into another "
                             "--out") from None
        f.seek(0)
        f.truncate()
        f.write(f"piprl (pid {os.getpid()})")
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def read_store(path: Path) -> list[Episode]:
    """The episodes an evaluation store (JSON lines, one episode each) holds. A last line cut short by a crash
    is dropped (its task runs again); anything else unreadable is an error naming the line."""
    from piprl.files import InputFileError, read_text

    if not path.exists():
        return []
    lines = read_text(path, max_bytes=1 << 30).splitlines()
    names = {f.name for f in dataclasses.fields(Episode)}
    out = []
    for i, line in enumerate(lines, 1):
        try:
            d = json.loads(line)
            if not isinstance(d, dict) or set(d) != names:
                raise ValueError("not an episode record")
            out.append(Episode.checked(d))
        except (ValueError, TypeError, RecursionError):
            if i == len(lines):
                break
            raise InputFileError(path, f"line {i} is not an episode record of this piprl") from None
    return out


def evaluate(agent: str, maps: str, repeats: int = 20, mode: Mode | None = None, seed: int = 0,
             backend: Backend = Backend(), cache_dir: Path | None = None, checkpoint: str | Path | None = None,
             store: Path | None = None, oracle: list[Episode] | None = None, progress: bool = True,
             deadline: float | None = None, tasks_file: str | Path | None = None,
             config: SimConfig | None = None) -> list[Episode]:
    """Every target of ``maps`` (map labels and ranges, or task ids: ``"P-U"``, ``"G7,U"``) × ``repeats``
    episodes (seeds ``seed … seed + repeats - 1``), tasks in parallel.

    ``store`` (a JSON-lines file) makes the run resumable: the episodes it already holds are not run again,
    and each task's episodes are appended as soon as the task finishes. ``oracle`` supplies the known-target
    oracle's episodes on the same tasks and seeds, so it is not run again for every agent. Past ``deadline``
    (``time.monotonic()``) no new task starts; the result then holds the tasks that finished. ``tasks_file``
    is a task file of the user's maps (``piprl tasks generate``); ``maps`` then names its labels. ``config``
    holds the simulator and radio settings (default: :class:`SimConfig`'s); ``mode``, when given, replaces its
    mode.
    """
    check_seeds(seed, repeats)
    make_agent(agent, checkpoint)  # fail here, before any worker starts, if the agent cannot be made
    ck = str(checkpoint) if checkpoint else None
    config = config or SimConfig()
    config = dataclasses.replace(config, mode=mode) if mode is not None else config
    all_tasks = load_tasks(tasks_file, config.radio)
    check_task_radio(tasks_file, config.radio)
    tasks = select_map_tasks(maps, all_tasks)
    seeds = list(range(seed, seed + repeats))
    with sole_writer(store):  # two runs appending to one store would run its tasks twice
        have = {(e.task, e.seed): e for e in read_store(store)} if store is not None else {}
        known: dict[str, dict[int, int]] = {}
        for e in oracle or []:
            known.setdefault(e.task, {})[e.seed] = e.actions
        jobs = []
        for t in tasks:
            todo = [s for s in seeds if (t.id, s) not in have]
            if todo:
                jobs.append((agent, t, todo, config, str(cache_dir) if cache_dir else None, ck, known.get(t.id)))
        out = [have[(t.id, s)] for t in tasks for s in seeds if (t.id, s) in have]
        with tqdm(total=len(tasks) * repeats, initial=len(out), unit="episode", desc=f"{agent} on {maps}",
                  disable=not progress) as bar:
            for _, episodes in run_jobs(_run_task, jobs, backend):
                if store is not None:
                    append_episodes(store, episodes)
                out += episodes
                bar.update(len(episodes))
                if deadline is not None and time.monotonic() >= deadline:
                    break  # the tasks not started are cancelled; a later run with the same store does them
    return in_task_order(out)


def in_task_order(episodes: list[Episode]) -> list[Episode]:
    """Episodes by map, task (A2 before A10) and seed: the order of every report."""
    return sorted(episodes, key=lambda e: (e.map, split_task_id(e.task, [e.map])[1], e.seed))


def append_episodes(store: Path, episodes: list[Episode]) -> None:
    """Add one task's episodes to a store, on disk when this returns: a crash loses at most the task being
    written. A last line a crash cut short (which :func:`read_store` drops) is cut off first, so the new
    lines do not run into it."""
    with open(store, "ab") as f:
        end = f.seek(0, os.SEEK_END)
        if end:
            with open(store, "rb") as r:
                r.seek(end - 1)
                if r.read(1) != b"\n":
                    r.seek(0)
                    f.truncate(r.read().rfind(b"\n") + 1)
        f.write("".join(json.dumps(dataclasses.asdict(e)) + "\n" for e in episodes).encode())
        f.flush()
        os.fsync(f.fileno())


def summarise(episodes: list[Episode]) -> list[dict]:
    """Per map and class (:func:`~piprl.experiments.classes.report_class`): NPL mean ± std, success rate,
    episodes."""
    from piprl.experiments.classes import CLASSES, report_class

    rows = []
    for m in sorted({e.map for e in episodes}):
        for c in CLASSES:
            sel = [e for e in episodes if e.map == m and report_class(e.link_state) == c]
            if sel:
                v = np.array([e.npl for e in sel])
                row = {"map": m, "class": c, "npl_mean": round(float(v.mean()), 3),
                       "npl_std": round(float(v.std()), 3),
                       "success_rate": round(float(np.mean([e.success for e in sel])), 3), "episodes": len(sel)}
                o = np.array([e.oracle_npl for e in sel if e.oracle_npl is not None])
                if len(o):
                    row.update(oracle_npl_mean=round(float(o.mean()), 3), oracle_npl_std=round(float(o.std()), 3))
                rows.append(row)
    return rows


def read_episodes_csv(path: Path) -> list[Episode]:
    """The episodes of an ``episodes.csv`` that :func:`write_reports` wrote (committed results keep only it)."""
    from piprl.files import InputFileError, read_text

    ints = {"link_state", "seed", "actions", "fewest_actions", "oracle_actions"}
    out = []
    for i, row in enumerate(csv.DictReader(read_text(path).splitlines()), 2):
        try:
            out.append(Episode.checked({k: None if v == "" else v == "True" if k == "success" else int(v) if k in ints
                                        else v if k in ("task", "map") else float(v) for k, v in row.items()}))
        except (TypeError, ValueError):
            raise InputFileError(path, f"line {i} is not an episode of this piprl") from None
    return out


def write_reports(episodes: list[Episode], out_dir: Path, config: dict) -> dict[str, Path]:
    """``npl.md`` (the table), ``episodes.csv`` and ``npl.json`` (table, episodes, configuration, seeds)."""
    from piprl.experiments.classes import CLASSES

    out_dir.mkdir(parents=True, exist_ok=True)
    rows = summarise(episodes)
    maps = sorted({r["map"] for r in rows})
    lines = [f"# NPL of {config['agent']} ({config['mode']} mode, {config['repeats']} repeats per target)", "",
             "| map | " + " | ".join(f"{c} NPL" for c in CLASSES) + " | success |",
             "|---|" + "---|" * 4]
    for m in maps:
        cells = []
        for c in CLASSES:
            r = next((r for r in rows if r["map"] == m and r["class"] == c), None)
            cells.append(f"{r['npl_mean']:.2f} ± {r['npl_std']:.2f}" if r else "-")
        sel = [e for e in episodes if e.map == m]
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {np.mean([e.success for e in sel]):.0%} |")
    if any("oracle_npl_mean" in r for r in rows):
        lines += ["", "Against the known-target oracle on the same tasks and seeds (actions / oracle's actions):", "",
                  "| map | " + " | ".join(f"{c} / oracle" for c in CLASSES) + " |", "|---|" + "---|" * 3]
        for m in maps:
            cells = []
            for c in CLASSES:
                r = next((r for r in rows if r["map"] == m and r["class"] == c and "oracle_npl_mean" in r), None)
                cells.append(f"{r['oracle_npl_mean']:.2f} ± {r['oracle_npl_std']:.2f}" if r else "-")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    if config.get("command"):
        lines += ["", f"Run by `{config['command']}`."]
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
