"""``piprl benchmark``: the shipped agents, zero-shot, on a split of buildings none of them was trained or tested
on, with the paper's test maps evaluated the same way beside it.

``run_benchmark(config, out)`` evaluates into one folder and can be stopped and run again at any time (the
evaluations keep the episodes they stored):

    out/config.json                 the configuration (a run continues only with the same one)
    out/log.jsonl                   one line per start: when, which piprl, what was left to do
    out/eval/SET/AGENT/             piprl evaluate folders; SET is ``split`` or ``reference`` (the paper's P–U)
    out/replays/SET/TASK.json|.png  one recorded episode per target, for the HTML report to play
    out/report/report.md            NPL by class (raw and over the oracle), the orderings, a per-building table
    out/report/index.html           the same as a browsable page, and report/targets/TASK.html per target
    out/report/results.json         every figure of the report
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from piprl.errors import BadValue
from piprl.experiments.protocol import check_seeds
from piprl.experiments.summary import CLASSES, class_bars, evaluation_figures, ordering
from piprl.files import read_json
from piprl.jobs import Backend
from piprl.navigation.simulator import SimConfig

AGENTS = ("oracle", "wan", "vslam", "piprl", "nprl")
# what a benchmark folder holds that users need; the episode stores, replays and locks stay in the run folder
EXPORTED = {"*": ("config.json", "log.jsonl", "timings.jsonl"),
            "eval/*/*/*": ("npl.md", "episodes.csv", "run.json", "settings.yaml"),
            "report/*": ("report.md", "results.json", "npl.png", "index.html", "style.css", "player.js"),
            "report/targets/*": ("*.html", "*.png")}


@dataclass(frozen=True)
class BenchmarkConfig:
    """What ``piprl benchmark`` runs.

    Attributes:
        tasks: the split's task set: a shipped one by name (``unseen``) or a task file.
        maps: which of its maps (``all``, or labels).
        reference_maps: maps of the paper's task file evaluated the same way beside the split, so a reader sees
            whether the paper's six test maps were representative (``""``: none).
        agents: evaluated in this order, the oracle first: every other agent's NPL over the oracle divides by its
            actions on the same task and seed.
        repeats, mode, seed: episodes per target (seeds ``seed`` … ``seed + repeats − 1``) and the simulator mode.
        replay_agent: whose episode (seed ``seed``) each target's page plays (``""``: no replays).
        sim: the simulator and radio settings (None: the defaults).
    """

    tasks: str = "unseen"
    maps: str = "all"
    reference_maps: str = "P-U"
    agents: tuple[str, ...] = AGENTS
    repeats: int = 3
    mode: str = "full"
    seed: int = 0
    replay_agent: str = "piprl"
    sim: SimConfig | None = None

    def __post_init__(self):
        check_seeds(self.seed, self.repeats)
        if not self.agents or self.agents[0] != "oracle" or len(set(self.agents)) != len(self.agents):
            raise BadValue(f"agents {', '.join(self.agents)}: the oracle first (the others' NPL over the oracle "
                           "divides by its actions), each agent once")
        unknown = [a for a in self.agents if a not in AGENTS]
        if unknown:
            raise BadValue(f"unknown agents {unknown}; the benchmark evaluates the shipped {', '.join(AGENTS)}")
        if self.replay_agent and self.replay_agent not in self.agents:
            raise BadValue(f"replay_agent {self.replay_agent!r} is not among the agents evaluated")
        if self.mode not in ("full", "fast"):
            raise BadValue(f"mode {self.mode!r}: full or fast")
        if self.sim is not None and (self.sim.mode, self.sim.horizon) != (SimConfig.mode, SimConfig.horizon):
            raise BadValue("the benchmark sets the mode itself; leave mode and horizon out of its settings")

    def sets(self) -> dict[str, tuple[str, str]]:
        """Each evaluated set by folder name: (task set, maps); the reference is the paper's targets as made under
        the benchmark's radio (:func:`piprl.navigation.tasks.paper_task_set`)."""
        from piprl.navigation.tasks import paper_task_set

        out = {"split": (self.tasks, self.maps)}
        if self.reference_maps:
            out["reference"] = (paper_task_set(self.sim_config().radio), self.reference_maps)
        return out

    def sim_config(self) -> SimConfig:
        return replace(self.sim or SimConfig(), mode=self.mode)

    def to_dict(self) -> dict:
        from piprl.experiments.settings import settings_form

        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "sim"}
        return {**d, "agents": list(self.agents), "sim": settings_form(self.sim, SimConfig())}

    @classmethod
    def from_dict(cls, d: dict) -> BenchmarkConfig:
        from piprl.experiments.settings import stored_settings

        if not isinstance(d, dict) or set(d) != {f.name for f in fields(cls)}:
            raise BadValue("not a benchmark configuration of this piprl")
        sim = stored_settings(d["sim"], "the benchmark's settings", SimConfig())
        return cls(**{**d, "agents": tuple(d["agents"]), "sim": sim})


def _tasks(config: BenchmarkConfig, name: str) -> list:
    from piprl.navigation.tasks import load_tasks, select_map_tasks

    task_set, maps = config.sets()[name]
    return select_map_tasks(maps, load_tasks(task_set, config.sim_config().radio))


def _store(out: Path, name: str, agent: str) -> Path:
    return out / "eval" / name / agent / "episodes.jsonl"


def _stored(config: BenchmarkConfig, out: Path, name: str, agent: str) -> list:
    from piprl.experiments.evaluate import read_store

    seeds = range(config.seed, config.seed + config.repeats)
    return [e for e in read_store(_store(out, name, agent)) if e.seed in seeds]


def _missing(config: BenchmarkConfig, out: Path) -> list[str]:
    """The evaluations without all their episodes, and the targets without a replay."""
    left = []
    for name in config.sets():
        expected = len(_tasks(config, name)) * config.repeats
        left += [f"eval/{name}/{a}" for a in config.agents if len(_stored(config, out, name, a)) < expected]
        if config.replay_agent and any(not (out / "replays" / name / f"{t.id}.json").exists()
                                       for t in _tasks(config, name)):
            left.append(f"replays/{name}")
    return left


def run_benchmark(config: BenchmarkConfig, out: Path, backend: Backend = Backend(), max_minutes: float | None = None,
                  progress: bool = True, log=print) -> dict:
    """Run what is missing (each agent on the split, then on the reference maps, in the order of ``agents``; then
    the replays), then write the report; returns its figures (``results.json``)."""
    from piprl.experiments.evaluate import evaluate, evaluation_folder, in_task_order, write_reports
    from piprl.experiments.provenance import hold_configuration, log_start
    from piprl.navigation.tasks import check_task_radio

    out = Path(out)
    for name, (task_set, _) in config.sets().items():
        _tasks(config, name)  # a split or maps that name no task fail before the folder is stamped
        check_task_radio(task_set, config.sim_config().radio)
    hold_configuration(out, config, "a benchmark")
    log_start(out, max_minutes, _missing(config, out))
    deadline = time.monotonic() + max_minutes * 60 if max_minutes else None
    sim = config.sim_config()
    for agent in config.agents:
        for name, (task_set, maps) in config.sets().items():
            if deadline is not None and time.monotonic() >= deadline:
                break
            folder = _store(out, name, agent).parent
            store = evaluation_folder(folder, agent, config.mode, None, config.sim, _tasks(config, name))
            oracle = None if agent == "oracle" else _stored(config, out, name, "oracle")
            t0, before = time.perf_counter(), len(_stored(config, out, name, agent))
            episodes = evaluate(agent, maps, config.repeats, config.mode, config.seed, backend, None, None,
                                store=store, oracle=oracle, progress=progress, deadline=deadline,
                                tasks_file=task_set, config=config.sim)
            write_reports(in_task_order(episodes), folder, {
                "agent": agent, "checkpoint": None, "tasks": task_set, "maps": maps, "repeats": config.repeats,
                "mode": config.mode, "seed": config.seed,
                "seeds": list(range(config.seed, config.seed + config.repeats)),
                "command": f"piprl evaluate --agent {agent} --tasks {task_set} --maps {maps} --repeats "
                           f"{config.repeats} --mode {config.mode} --seed {config.seed} --out {folder}"})
            _timed(out, backend, f"eval/{name}/{agent}", len(episodes) - before, time.perf_counter() - t0)
            log(f"  {agent} on {name} ({maps}): {len(episodes)} episodes ({time.perf_counter() - t0:.0f} s)")
    if config.replay_agent:
        from piprl.experiments.replay import record_missing

        for name in config.sets():
            t0, tasks = time.perf_counter(), _tasks(config, name)
            record_missing(config.replay_agent, tasks, config.seed, sim, out / "replays" / name, backend=backend,
                           deadline=deadline, progress=progress)
            _timed(out, backend, f"replays/{name}", None, time.perf_counter() - t0)
    results = collect_results(config, out)
    write_report(results, config, out)
    return results


def export(out: Path, dest: Path) -> list[Path]:
    """Copy a benchmark's results (:data:`EXPORTED`) to ``dest``, keeping the layout; the files written."""
    from piprl.experiments.export import export_results

    return export_results(out, dest, EXPORTED, "piprl benchmark")


def _timed(out: Path, backend: Backend, stage: str, episodes: int | None, wall_s: float) -> None:
    """One line of ``timings.jsonl``: a stage of this start, its wall-clock seconds and the workers it had."""
    if episodes == 0 or wall_s < 0.5:
        return  # nothing ran: the stage was done already
    import os

    workers = backend.workers or (os.cpu_count() if backend.kind == "process" else None)  # Ray: the cluster's
    with open(out / "timings.jsonl", "a") as f:
        f.write(json.dumps({"stage": stage, "episodes": episodes, "wall_s": round(wall_s, 1), "backend": backend.kind,
                            "workers": workers}) + "\n")


def collect_results(config: BenchmarkConfig, out: Path) -> dict:
    """Every figure of the report, from the run folder as it is (a stopped run gives a partial report)."""
    from piprl.experiments.stats import difference_interval
    from piprl.navigation.tasks import load_tasks, task_file

    res: dict = {"config": config.to_dict(), "sets": {}, "missing": _missing(config, out),
                 "dropped": read_json(task_file(config.tasks)).get("dropped", {}),
                 "timings": [json.loads(line) for line in (out / "timings.jsonl").read_text().splitlines()
                             if line.strip()] if (out / "timings.jsonl").exists() else [],
                 "log": [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines() if line.strip()]
                 if (out / "log.jsonl").exists() else []}
    for name, (task_set, _) in config.sets().items():
        tasks = _tasks(config, name)
        maps = load_tasks(task_set)
        stored = {a: eps for a in config.agents if (eps := _stored(config, out, name, a))}  # each store read once
        ev = {a: evaluation_figures(eps) for a, eps in stored.items()}
        orderings = []
        for a, b, ratio, claim in (("piprl", "wan", 1.0, "PiPRL < WAN in 2+-NLOS (NPL difference)"),
                                   ("wan", "nprl", 1.0, "WAN < NPRL in 2+-NLOS (NPL difference)"),
                                   ("piprl", "nprl", 0.6, "PiPRL ≤ 0.6 × NPRL in 2+-NLOS (PiPRL − 0.6 · NPRL)"),
                                   ("piprl", "vslam", 1.0, "PiPRL < V-SLAM in 2+-NLOS (NPL difference)")):
            if a in ev and b in ev and ev[a]["per_target"]["2+-NLOS"] and ev[b]["per_target"]["2+-NLOS"]:
                d = difference_interval(ev[a]["per_target"]["2+-NLOS"], ev[b]["per_target"]["2+-NLOS"], ratio)
                orderings.append(ordering(claim, d))
        buildings = {}
        for label in dict.fromkeys(t.label for t in tasks):
            ids = [t.id for t in tasks if t.label == label]
            row = {"scene": Path(maps[label].scene).name.split(".")[0], "targets": len(ids), "agents": {}}
            for a, episodes in stored.items():
                if eps := [e for e in episodes if e.task in ids]:
                    row["agents"][a] = {"npl": round(float(np.mean([e.npl for e in eps])), 3),
                                        "found": round(float(np.mean([e.success for e in eps])), 3),
                                        "episodes": len(eps)}
            buildings[label] = row
        cpu = {a: round(sum(e.seconds for e in stored.get(a, [])), 1) for a in config.agents}
        res["sets"][name] = {"episode_seconds": cpu, "tasks": config.sets()[name][0], "maps": config.sets()[name][1],
                             "targets": len(tasks),
                             "buildings": buildings, "evaluation": ev, "orderings": orderings}
    return res


# ------------------------------------------------------------------------------------------------- report
SET_TITLES = {"split": "the split", "reference": "the paper's test maps"}


def write_report(res: dict, config: BenchmarkConfig, out: Path) -> Path:
    """``report.md``, ``npl.png``, ``results.json`` and the HTML report into ``out/report``."""
    from piprl.experiments import html_report
    from piprl.experiments.html_report import target_section

    folder = out / "report"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    _figure(res, folder / "npl.png")
    sets = res["sets"]
    split = sets["split"]
    lines = ["# Zero-shot benchmark", "",
             f"The shipped agents on {split['targets']} targets of {len(split['buildings'])} buildings of the task set "
             f"`{config.tasks}` (maps {config.maps}) that no agent was trained or tested on"
             + (f", and on the paper's test maps {config.reference_maps} the same way" if "reference" in sets else "")
             + f": {config.repeats} repeats per target, {config.mode} mode, seeds {config.seed}–"
             f"{config.seed + config.repeats - 1}. NPL is actions over the fewest possible (a failure counts the "
             "horizon); over the oracle, actions over the known-target oracle's on the same task and seed. "
             "Intervals are 95 % bootstrap intervals over targets.", ""]
    if res["missing"]:
        lines += ["**Not complete yet** (run the same command again to continue): " + ", ".join(res["missing"]) + ".",
                  ""]
    runs = [r for r in res["log"] if r.get("left")]
    if runs:
        lines += ["Run by: " + "; ".join(f"{r['code']} from {r['started']}" for r in runs) + " (`log.jsonl`).", ""]
    for key, title in (("class_mean", "NPL by link-state class"), ("class_mean_oracle", "NPL over the oracle's")):
        lines += [f"## {title}", "", "| agent | maps | " + " | ".join(CLASSES) + " | found |",
                  "|---|---|---|---|---|---|"]
        for a in config.agents:
            for s in sets:
                d = sets[s]["evaluation"].get(a)
                cells = [_interval_text((d or {}).get(key, {}).get(c)) for c in CLASSES]
                found = f"{d['successes'] / d['episodes']:.0%}" if d else "-"
                lines.append(f"| {a} | {SET_TITLES[s]} | " + " | ".join(cells) + f" | {found} |")
        lines.append("")
    lines += ["![Bar chart: each agent's mean NPL per link-state class on the split and on the paper's test maps, with "
              "95 % intervals](npl.png)", ""]
    claims = list(dict.fromkeys(o["claim"] for s in sets.values() for o in s["orderings"]))
    lines += ["## The orderings", ""]
    if claims:
        lines += ["A claim *holds* when its whole interval lies below 0, *does not hold* when it lies above, and is "
                  "*not told apart* otherwise.", "", "| claim | maps | estimate [95 % interval] | targets | verdict |",
                  "|---|---|---|---|---|"]
        for claim in claims:
            for s, d in sets.items():
                o = next((o for o in d["orderings"] if o["claim"] == claim), None)
                if o is not None:
                    lines.append(f"| {claim} | {SET_TITLES[s]} | {o['estimate']:.2f} [{o['low']:.2f}, {o['high']:.2f}]"
                                 f" | {o['n']} | {o['verdict']} |")
    else:
        lines.append("None yet: each needs both of its agents evaluated on higher-order NLOS targets.")
    lines.append("")
    for s, d in sets.items():
        lines += [f"## Per building: {SET_TITLES[s]}", "", "Mean NPL over the building's targets and repeats, and the "
                  "share of episodes that found the transmitter.", "",
                  "| building | scene | targets | " + " | ".join(config.agents) + " |",
                  "|---|---|---|" + "---|" * len(config.agents)]
        for label, b in d["buildings"].items():
            cells = [f"{r['npl']:.2f} ({r['found']:.0%})" if (r := b["agents"].get(a)) else "-" for a in config.agents]
            lines.append(f"| {label} | {b['scene']} | {b['targets']} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += _cost_lines(res, config)
    if res["dropped"]:
        lines += ["## Buildings left out of the split", "", "| building | why |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in res["dropped"].items()]
        lines.append("")
    pages = []
    for s in sets:
        more, set_pages = target_section(f"Every target: {SET_TITLES[s]}", _tasks(config, s), sets[s]["evaluation"],
                                         config.repeats, out / "replays" / s, config.replay_agent, config.seed)
        lines += more
        pages += set_pages
    return html_report.write_report(folder, "Zero-shot benchmark", lines, pages)


def _cost_lines(res: dict, config: BenchmarkConfig) -> list[str]:
    """What each stage took: wall-clock over every start of the run (``timings.jsonl``), and the episodes' own
    seconds summed (the CPU time on one core each, the radio maps already cached)."""
    if not res["timings"]:
        return []
    lines = ["## Cost", "", "Wall-clock minutes of each stage, summed over the run's starts, with the workers it had; "
             "the episodes' own seconds summed (one core each). Radio maps are not in it: the task generator traced "
             "them into the cache.", "", "| stage | episodes run | wall-clock (min) | workers | episodes' CPU (min) |",
             "|---|---|---|---|---|"]
    stages = list(dict.fromkeys(t["stage"] for t in res["timings"]))
    for stage in stages:
        rows = [t for t in res["timings"] if t["stage"] == stage]
        workers = ", ".join(sorted({f"{t['workers']} {t['backend']}" for t in rows}))
        kind, name, *agent = stage.split("/")
        cpu = res["sets"].get(name, {}).get("episode_seconds", {}).get(agent[0]) if kind == "eval" and agent else None
        episodes = sum(t["episodes"] or 0 for t in rows) if kind == "eval" else "-"
        lines.append(f"| {stage} | {episodes} | {sum(t['wall_s'] for t in rows) / 60:.1f} | {workers} | "
                     + (f"{cpu / 60:.1f}" if cpu is not None else "-") + " |")
    total = sum(t["wall_s"] for t in res["timings"]) / 60
    return [*lines, f"| all | | {total:.1f} | | |", ""]


def _interval_text(d: dict | None) -> str:
    return f"{d['estimate']:.2f} [{d['low']:.2f}, {d['high']:.2f}]" if d else "-"


def _figure(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets = res["sets"]
    fig, axes = plt.subplots(1, len(sets), figsize=(6.5 * len(sets), 4.2), sharey=True, squeeze=False)
    for ax, (s, d) in zip(axes[0], sets.items(), strict=True):
        class_bars(ax, d["evaluation"])
        ax.set_title(f"{SET_TITLES[s]} ({d['targets']} targets)")
    axes[0][0].set_ylabel("NPL, mean over targets (95 % interval)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
