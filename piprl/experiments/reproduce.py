"""The paper's experiment end to end: the trainings, the evaluations, Tables 1–3, figures and the orderings.

``reproduce(config, out)`` runs (or reuses) everything into one folder and can be stopped and run again at
any time: trainings resume from their checkpoints, evaluations keep the episodes they stored.

    out/config.json            the configuration, settings included (a run continues only with the same one)
    out/log.jsonl              one line per start: when, which piprl (version, git commit), what was left to do
    out/train/VARIANT/         piprl train folders: piprl, nprl, piprl-no-snr, piprl-no-link-state (with
                               ``seeds`` > 1 also VARIANT_seedS, one per further training seed)
    out/eval/AGENT/            piprl evaluate folders: oracle, wan, vslam and each training run
    out/report/report.md       Tables 1–3, the paper's numbers beside them, each ordering with its interval
    out/report/*.png           training curves, NPL per class with intervals
    out/report/results.json    every figure of the report

:func:`export` copies what users need from it (no checkpoints, logs or episode stores) to a folder to commit.
"""

from __future__ import annotations

import json
import time
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from piprl.agents.encoding import DEG_SCALED
from piprl.agents.learner import LearnerConfig
from piprl.errors import BadValue
from piprl.experiments.checkpoints import saved_copies
from piprl.experiments.provenance import hold_configuration, log_start
from piprl.experiments.settings import (
    changed_settings,
    radio_world_of,
    settings_as_run,
    settings_form,
    stored_settings,
    world_settings,
)
from piprl.experiments.summary import CLASSES, class_bars, evaluation_figures, ordering
from piprl.experiments.train import TrainConfig
from piprl.jobs import Backend, JobQueue, one_core
from piprl.navigation.simulator import SimConfig

VARIANTS = {"piprl": ("piprl", None), "nprl": ("nprl", None), "piprl-no-snr": ("piprl", "snr"),
            "piprl-no-link-state": ("piprl", "link-state")}
BASELINES = ("oracle", "wan", "vslam")


@dataclass(frozen=True)
class ReproduceConfig:
    """What ``piprl reproduce`` runs: the paper's protocol by default, :meth:`quick` for a few minutes.

    Attributes:
        train: the training protocol every variant trains by (:class:`~piprl.experiments.train.TrainConfig`:
            the tasks, the caps, rotation, episodes side by side, the learner's PPO and encoding); each variant
            sets its own agent, ablation and seed in it, and ``sim`` gives its settings.
        eval_maps, repeats, eval_mode: the evaluation protocol (P–U, 20 repeats, full mode); ``eval_maps`` names
            maps or tasks as ``piprl evaluate --maps`` does.
        variants: trained agents (keys of :data:`VARIANTS`); baselines: the untrained ones.
        seed: training seed of every variant, first evaluation seed.
        seeds: training runs of each variant, with seeds ``seed``, ``seed + 1``, …; every run is evaluated on
            the same episodes, and the orderings resample runs, then targets.
        sim: the simulator and radio settings of every training and evaluation (``--config``; None: the
            defaults). Its mode and horizon are the protocol's (fast mode and ``train.horizon`` for training,
            ``eval_mode`` for evaluation), so the settings leave them at their defaults.
    """

    train: TrainConfig = field(default_factory=TrainConfig)
    eval_maps: str = "P-U"
    repeats: int = 20
    eval_mode: str = "full"
    variants: tuple[str, ...] = tuple(VARIANTS)
    baselines: tuple[str, ...] = BASELINES
    seed: int = 0
    seeds: int = 1
    sim: SimConfig | None = None

    def __post_init__(self):
        if self.sim is not None and (self.sim.mode, self.sim.horizon) != (SimConfig.mode, SimConfig.horizon):
            raise BadValue("the reproduction sets mode (fast for training, full for evaluation) and the horizon "
                           "itself; leave mode and horizon out of its settings")
        if not isinstance(self.train, TrainConfig) or self.train.sim is not None or self.train.mode != "fast":
            raise BadValue("ReproduceConfig.train: a training protocol in fast mode, its settings in sim")
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise BadValue(f"seeds must be a whole number of training runs, 1 or more, got {self.seeds!r}")
        unknown = [v for v in self.variants if v not in VARIANTS] + [b for b in self.baselines if b not in BASELINES]
        if unknown:
            raise BadValue(f"unknown agents {unknown}; trained: {', '.join(VARIANTS)}; baselines: "
                           f"{', '.join(BASELINES)}")

    @classmethod
    def quick(cls) -> ReproduceConfig:
        """A small subset end to end (minutes on 2 cores): one LOS, one first-order and two higher-order
        NLOS training tasks with a low cap, two repeats on one test map in fast mode, in the quick radio world
        (its 14 radio maps trace in seconds each, the default world's in a minute or more)."""
        return cls(train=TrainConfig(tasks="A1,A4,A7,A8", max_episodes=12, horizon=300, rotation_tasks=1,
                                     rotation_max_episodes=4), eval_maps="U", repeats=2, eval_mode="fast",
                   sim=world_settings("quick"))

    def to_dict(self) -> dict:
        d = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items() if k != "train"}
        return {"train": self.train.to_dict(), **d,
                "sim": settings_form(self.sim, SimConfig())}

    @classmethod
    def from_dict(cls, d: dict) -> ReproduceConfig:
        names = {f.name for f in fields(cls)}
        if isinstance(d, dict) and "sim" not in d:
            d = {**d, "sim": None}  # a run from before settings files: the defaults
        if isinstance(d, dict) and "seeds" not in d:
            d = {**d, "seeds": 1}  # a run from before several training seeds: one
        if isinstance(d, dict) and "train" not in d:
            d = _flat_protocol(d)
        if not isinstance(d, dict) or set(d) != names:
            raise BadValue("not a reproduce configuration of this piprl")
        sim = stored_settings(d["sim"], "the reproduction's settings", SimConfig())
        try:
            train = d["train"]
            if isinstance(train, dict) and train.get("sim") is None:  # the reproduction's sim holds the settings
                train = {**train, "sim": settings_form(None, SimConfig(mode=train["mode"], horizon=train["horizon"]))}
            train = TrainConfig.from_dict(train)
        except (KeyError, TypeError, AttributeError) as e:
            raise BadValue(f"not a reproduce configuration of this piprl (train: {type(e).__name__})") from None
        rest = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k not in ("sim", "train")}
        return cls(train=train, **rest, sim=sim)

    def runs(self, agent: str) -> list[str]:
        """An agent's runs by folder name: for a variant ``agent`` (seed ``seed``), then ``agent_seedS``; a
        baseline trains nothing and is its own one run."""
        if agent not in VARIANTS:
            return [agent]
        return [agent] + [f"{agent}_seed{self.seed + k}" for k in range(1, self.seeds)]

    def trained(self) -> list[tuple[str, str, int]]:
        """Every training run: (folder name, variant, training seed)."""
        return [(name, v, self.seed + k) for v in self.variants for k, name in enumerate(self.runs(v))]

    def train_config(self, variant: str, seed: int | None = None) -> TrainConfig:
        """The protocol with this variant's agent, ablation and training seed, and the reproduction's settings."""
        agent, ablate = VARIANTS[variant]
        seed = self.seed if seed is None else seed
        learner = replace(self.train.learner, agent=agent, ablate=ablate, seed=seed)
        return replace(self.train, learner=learner, sim=self.sim)


def _flat_protocol(d: dict) -> dict:
    """A reproduction's configuration from before it held a TrainConfig: its protocol fields lay flat beside the
    rest. Before encodings its networks read deg-scaled features and scaled rewards by 0.05; the one run made
    with an encoding in that layout scaled them by 0.005. All of them put the neural waypoint 2.5 m along its
    angle."""
    from piprl.agents.ppo import PPOConfig

    flat = ("train_tasks", "max_episodes", "horizon", "rotation_tasks", "rotation_max_episodes", "num_envs")
    if not all(k in d for k in flat):
        return d
    encoding = d.get("encoding", DEG_SCALED)
    learner = LearnerConfig(encoding=encoding, ppo=PPOConfig(reward_scale=0.05 if "encoding" not in d else 0.005),
                            waypoint_to_wall=False)
    train = TrainConfig(learner=learner, tasks=d["train_tasks"], max_episodes=d["max_episodes"],
                        horizon=d["horizon"], rotation_tasks=d["rotation_tasks"],
                        rotation_max_episodes=d["rotation_max_episodes"], num_envs=d["num_envs"])
    return {"train": train.to_dict(), **{k: v for k, v in d.items() if k not in (*flat, "encoding")}}


def _train(name: str, variant: str, seed: int, config: dict, out_dir: str, stop_at_unix_s: float | None) -> dict:
    """Worker: train (or continue) one training run of a variant until ``stop_at_unix_s`` (wall clock: a job may
    start late, when a worker frees up, or on another machine of a Ray cluster); how far it got."""
    from piprl.experiments.train import Trainer

    one_core()
    cfg = ReproduceConfig.from_dict(config).train_config(variant, seed)
    out = Path(out_dir)
    trainer = Trainer(cfg, out, command=train_command(cfg, out), resume=bool(saved_copies(out / "checkpoint.pt")))
    max_seconds = None if stop_at_unix_s is None else stop_at_unix_s - time.time()
    if trainer.stage_index < len(trainer.stages) and (max_seconds is None or max_seconds > 0):
        trainer.run(progress=False, max_seconds=max_seconds)
    return {"variant": name, "stages_done": trainer.stage_index, "stages": len(trainer.stages)}


def _unfinished_trainings(config: ReproduceConfig, out: Path) -> list[str]:
    """The training runs that have not run through all their stages."""
    return [name for name, _, _ in config.trained() if (s := _status(out, name)) is None or s[0] < s[1]]


def _missing_parts(config: ReproduceConfig, out: Path) -> list[str]:
    """The trainings not finished and the evaluations without all their episodes, as the run starts."""
    left = [f"train/{v}" for v in _unfinished_trainings(config, out)]
    expected = _expected_episodes(config)
    return left + [f"eval/{name}" for name in _agents(config) if len(_stored_episodes(config, out, name)) < expected]


def _agents(config: ReproduceConfig) -> list[str]:
    """Every evaluated agent, the oracle first (the others are normalised by it), then each training run."""
    return list(dict.fromkeys(("oracle", *config.baselines, *(name for name, _, _ in config.trained()))))


def _stored_episodes(config: ReproduceConfig, out: Path, name: str) -> list:
    """The episodes of ``name``'s evaluation store that belong to this run's seeds."""
    from piprl.experiments.evaluate import read_store

    seeds = range(config.seed, config.seed + config.repeats)
    return [e for e in read_store(out / "eval" / name / "episodes.jsonl") if e.seed in seeds]


def _evaluated(config: ReproduceConfig, out: Path, name: str) -> tuple[str, Path | None]:
    """The agent an evaluation runs, and its policy: a training run's ``policy.pt``, or None for a baseline."""
    variant = _variant_of(config, name)
    return (VARIANTS[variant][0], out / "train" / name / "policy.pt") if variant else (name, None)


def _protocol_tasks(config: ReproduceConfig) -> dict:
    """The maps and targets the protocol trains and evaluates on: the training's task file, or by default the A–U
    set made under the run's radio (:func:`piprl.navigation.tasks.paper_task_set`)."""
    from piprl.navigation.tasks import load_tasks

    return load_tasks(config.train.tasks_file, (config.sim or SimConfig()).radio)


def _expected_episodes(config: ReproduceConfig) -> int:
    from piprl.navigation.tasks import select_map_tasks

    # maps or task ids, as evaluate reads them
    return len(select_map_tasks(config.eval_maps, _protocol_tasks(config))) * config.repeats


def train_command(cfg, out: Path) -> str:
    """The ``piprl train`` command that runs exactly this training (what ``piprl reproduce`` runs for a variant)."""
    lc = cfg.learner
    return (f"piprl train --agent {lc.agent}" + (f" --ablate {lc.ablate}" if lc.ablate else "")
            + f" --maps {cfg.tasks}" + (f" --tasks {cfg.tasks_file}" if cfg.tasks_file else "")
            + f" --max-episodes {cfg.max_episodes} --horizon {cfg.horizon} --rotation-tasks "
              f"{cfg.rotation_tasks} --rotation-max-episodes {cfg.rotation_max_episodes} --num-envs {cfg.num_envs} "
              f"--seed {lc.seed} --encoding {lc.encoding}"
            + (f" --config {out / 'settings.yaml'}" if cfg.sim is not None else "")
            + f" --out {out}  # run by piprl reproduce")


def _variant_of(config: ReproduceConfig, name: str) -> str | None:
    """The variant a training run's folder name belongs to; None for a baseline."""
    return next((v for run, v, _ in config.trained() if run == name), None)


def _status(out: Path, variant: str) -> tuple[int, int] | None:
    doc = out / "train" / variant / "training.json"
    if not doc.exists():
        return None
    from piprl.experiments.train import read_training_json

    d = read_training_json(doc)
    return d["stages_done"], d["stages"]


def reproduce(config: ReproduceConfig, out: Path, backend: Backend = Backend(), max_minutes: float | None = None,
              progress: bool = True, log=print) -> dict:
    """Run what is missing, then write the report; returns the report's figures (``results.json``)."""
    out = Path(out)
    hold_configuration(out, config, "a reproduction")
    deadline = time.monotonic() + max_minutes * 60 if max_minutes else None
    log_start(out, max_minutes, _missing_parts(config, out))

    with Schedule(config, out, backend, deadline, progress, log) as schedule:
        schedule.run()
    _record_replays(config, out, backend, deadline, progress)
    results = collect_results(config, out)
    write_report(results, out / "report")
    return results


def replay_agent(config: ReproduceConfig) -> str | None:
    """Whose episode each target's page plays: PiPRL's first training run, else the first baseline after the
    oracle, else the oracle."""
    if "piprl" in config.variants:
        return "piprl"
    return next((b for b in config.baselines if b != "oracle"), "oracle" if config.baselines else None)


def _record_replays(config: ReproduceConfig, out: Path, backend: Backend, deadline: float | None,
                    progress: bool) -> None:
    """Once the replay agent's evaluation is complete, its episode with the first seed on every evaluated target."""
    from piprl.experiments.replay import record_missing
    from piprl.navigation.tasks import select_map_tasks

    name = replay_agent(config)
    if name is None or len(_stored_episodes(config, out, name)) < _expected_episodes(config):
        return
    agent, checkpoint = _evaluated(config, out, name)
    sim = replace(config.sim or SimConfig(), mode=config.eval_mode)
    record_missing(agent, select_map_tasks(config.eval_maps, _protocol_tasks(config)), config.seed, sim,
                   out / "replays", checkpoint, backend, deadline, progress)


class Schedule:
    """Every job of a reproduction in one queue of workers: the unfinished trainings first, then each
    evaluation task (one target's repeats) as soon as it can run: the oracle's at once; another agent's once
    its training is done and the oracle's episodes of that target are in (they give the oracle-normalised NPL).
    So evaluations do not wait for the last training, nor one agent for another, and no worker idles while a
    job could run.

    No more jobs are queued than there are workers, so past the deadline nothing new starts: a training stops
    at the deadline on its own (keeping its checkpoint), and the evaluation tasks running finish and are stored.
    """

    def __init__(self, config: ReproduceConfig, out: Path, backend: Backend, deadline: float | None,
                 progress: bool, log):
        from piprl.navigation.tasks import check_task_radio, select_map_tasks

        self.config, self.out, self.deadline, self.log = config, out, deadline, log
        self.sim = replace(config.sim or SimConfig(), mode=config.eval_mode)
        check_task_radio(config.train.tasks_file, self.sim.radio)
        self.tasks = select_map_tasks(config.eval_maps, _protocol_tasks(config))
        self.seeds = list(range(config.seed, config.seed + config.repeats))
        self.expected = len(self.tasks) * len(self.seeds)  # episodes of a complete evaluation
        self.runs = {name: (v, seed) for name, v, seed in config.trained()}
        self.to_train = _unfinished_trainings(config, out)  # not yet queued
        self.untrained = set(self.to_train)  # not yet finished
        self.closed = list(_agents(config))  # evaluations whose folder is not open yet
        self.episodes: dict[str, dict] = {}  # open evaluation -> {(task id, seed): Episode}, stored or new
        self.blocked: dict[str, list] = {}  # open evaluation -> its (task, seeds) waiting for the oracle's
        self.ready: list[tuple[str, object, list[int]]] = []  # (evaluation, task, seeds) that can run now
        self.stores: dict[str, Path] = {}
        self.queue = JobQueue(backend)
        self.locks = ExitStack()
        self.bar = tqdm(total=len(self.closed) * self.expected, unit="episode",
                        desc="evaluations", disable=not progress)
        self.progress = progress
        self.train_bar = tqdm(disable=True)  # shown once the run starts training

    def __enter__(self) -> Schedule:
        return self

    def __exit__(self, *exc) -> None:
        self.queue.close()
        self.bar.close()
        self.train_bar.close()
        for name in self.episodes:  # the tables, also of a stopped run's partial evaluations
            if 0 < len(self.episodes[name]) < self.expected:
                self._write_reports(name)
        self.locks.close()

    def run(self) -> None:
        if self.to_train:
            from piprl.experiments.train import plan_stages

            self.log(f"training {', '.join(self.to_train)} ({self.config.train.tasks}, at most "
                     f"{self.config.train.max_episodes} episodes per task)")
            # a training's stages are its tasks and NPRL's rotation revisits, fixed by its configuration
            stages = sum(len(plan_stages(self.config.train_config(v, seed))) for v, seed in self.runs.values())
            self.train_bar = tqdm(total=stages, unit="stage", desc="trainings", disable=not self.progress)
            self._show_training()
        self._fill()
        for (kind, name), result in self.queue.results(on_wait=self._show_training):
            if kind == "train":
                self.log(f"  {name}: {result['stages_done']}/{result['stages']} stages")
                if result["stages_done"] == result["stages"]:
                    self.untrained.discard(name)
                self._show_training()
            else:
                self._store(name, result)
            self._fill()

    def _show_training(self) -> None:
        """The trainings' bar: stages done over all training runs, from each run's ``training.json``."""
        if self.train_bar.disable:
            return
        try:
            stages = [s for name in self.runs if (s := _status(self.out, name)) is not None]
        except (OSError, ValueError, KeyError):  # a file being replaced, or one a user broke: the run reports it
            return
        self.train_bar.n = sum(s[0] for s in stages)
        self.train_bar.refresh()

    def _time_left(self) -> bool:
        return self.deadline is None or time.monotonic() < self.deadline

    def _fill(self) -> None:
        """Queue what can run, trainings first, up to one job per worker."""
        from piprl.experiments.evaluate import _run_task

        self._open_evaluations()
        while self._time_left() and len(self.queue) < self.queue.workers and (self.to_train or self.ready):
            if self.to_train:
                name = self.to_train.pop(0)
                stop_at = None if self.deadline is None else time.time() + (self.deadline - time.monotonic())
                self.queue.submit(("train", name), _train, name, *self.runs[name], self.config.to_dict(),
                                  str(self.out / "train" / name), stop_at)
                continue
            name, task, seeds = self.ready.pop(0)
            agent, checkpoint = _evaluated(self.config, self.out, name)
            oracle = None if name == "oracle" else {s: self.episodes["oracle"][(task.id, s)].actions for s in seeds}
            self.queue.submit(("eval", name), _run_task, agent, task, seeds, self.sim, None,
                              str(checkpoint) if checkpoint else None, oracle)

    def _open_evaluations(self) -> None:
        """Open the folder of each evaluation that can start (the oracle's at once, a trained agent's once its
        training is done), and make ready each task whose oracle episodes are in."""
        from piprl.agents.registry import make_agent
        from piprl.experiments.evaluate import evaluation_folder, sole_writer

        for name in list(self.closed):
            if not self._time_left() or name in self.untrained or (name != "oracle" and "oracle" in self.closed):
                continue
            agent, checkpoint = _evaluated(self.config, self.out, name)
            make_agent(agent, checkpoint)  # a policy that cannot be loaded fails here, not in every worker
            store = evaluation_folder(self.out / "eval" / name, agent, self.config.eval_mode, checkpoint,
                                      self.config.sim, self.tasks)
            self.locks.enter_context(sole_writer(store))
            self.stores[name] = store
            self.episodes[name] = {(e.task, e.seed): e for e in _stored_episodes(self.config, self.out, name)}
            self.bar.update(len(self.episodes[name]))
            self.blocked[name] = [(t, todo) for t in self.tasks
                                  if (todo := [s for s in self.seeds if (t.id, s) not in self.episodes[name]])]
            self.closed.remove(name)
            if not self.blocked[name]:
                self._write_reports(name)  # all there already: the tables follow this code's report
        oracle = self.episodes.get("oracle", {})
        for name, waiting in self.blocked.items():
            can = [(t, todo) for t, todo in waiting if name == "oracle" or all((t.id, s) in oracle for s in todo)]
            self.ready += [(name, t, todo) for t, todo in can]
            self.blocked[name] = [w for w in waiting if w not in can]

    def _store(self, name: str, episodes: list) -> None:
        from piprl.experiments.evaluate import append_episodes

        append_episodes(self.stores[name], episodes)
        self.episodes[name].update({(e.task, e.seed): e for e in episodes})
        self.bar.update(len(episodes))
        if len(self.episodes[name]) == self.expected:
            self._write_reports(name)

    def _write_reports(self, name: str) -> None:
        from piprl.experiments.evaluate import in_task_order, write_reports

        write_reports(in_task_order(list(self.episodes[name].values())), self.stores[name].parent,
                      evaluation_report(self.config, self.out, name))


def evaluation_report(config: ReproduceConfig, out: Path, name: str) -> dict:
    """What an evaluation folder's ``npl.md``/``npl.json`` record of how it ran: the ``piprl evaluate`` command
    that runs (or continues) exactly this evaluation, its seeds and settings."""
    from piprl.experiments.evaluate import evaluation_stamp

    agent, checkpoint = _evaluated(config, out, name)
    folder = out / "eval" / name
    command = (f"piprl evaluate --agent {agent}" + (f" --checkpoint {checkpoint}" if checkpoint else "")
               + f" --maps {config.eval_maps} --repeats {config.repeats} --mode {config.eval_mode} --seed {config.seed}"
               + ("" if name == "oracle" else f" --oracle-from {out / 'eval' / 'oracle'}")
               + (f" --config {folder / 'settings.yaml'}" if config.sim is not None else "")
               + f" --out {folder}")
    return {"agent": agent, "checkpoint": str(checkpoint) if checkpoint else None, "tasks": None,
            "maps": config.eval_maps, "repeats": config.repeats, "mode": config.eval_mode, "seed": config.seed,
            "seeds": list(range(config.seed, config.seed + config.repeats)),
            "settings": evaluation_stamp(agent, config.eval_mode, checkpoint, config.sim)["settings"],
            "command": command}


# what a run folder holds that users need, by where it lies; the rest (checkpoints, TensorBoard logs, episode stores,
# locks) is the run's working state
EXPORTED = {"*": ("config.json", "log.jsonl"),
            "train/*/*": ("training.json", "policy.json", "policy.pt", "settings.yaml"),
            "eval/*/*": ("npl.md", "episodes.csv", "run.json", "settings.yaml"),
            "report/*": ("report.md", "results.json", "training.png", "npl.png", "index.html", "style.css",
                         "player.js"),
            "report/targets/*": ("*.html", "*.png")}


def export(out: Path, dest: Path) -> list[Path]:
    """Copy a reproduction's results (:data:`EXPORTED`) to ``dest``, keeping the layout
    (:func:`~piprl.experiments.export.export_results`). Returns the files written."""
    from piprl.experiments.export import export_results

    return export_results(out, dest, EXPORTED, "piprl reproduce")


# ------------------------------------------------------------------------------------------------ results
def collect_results(config: ReproduceConfig, out: Path) -> dict:
    """Everything the report shows, from the run folders as they are (a partial run gives a partial report)."""
    from piprl.experiments.stats import Interval, mean_interval, runs_interval
    from piprl.experiments.train import read_training_json

    res: dict = {"config": config.to_dict(), "training": {}, "evaluation": {}, "orderings": [], "missing": [],
                 "log": [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines() if line.strip()]
                 if (out / "log.jsonl").exists() else []}
    for v, _, _ in config.trained():
        doc = out / "train" / v / "training.json"
        if not doc.exists():
            res["missing"].append(f"training of {v}")
            continue
        d = read_training_json(doc)
        res["training"][v] = {"stages_done": d["stages_done"], "stages": d["stages"], "records": d["records"]}
        if d["stages_done"] < d["stages"]:
            res["missing"].append(f"training of {v} ({d['stages_done']}/{d['stages']} stages)")
    expected = _expected_episodes(config)
    for name in _agents(config):
        episodes = _stored_episodes(config, out, name)
        if len(episodes) < expected:
            res["missing"].append(f"evaluation of {name} ({len(episodes)}/{expected} episodes)")
        if episodes:
            res["evaluation"][name] = evaluation_figures(episodes)
    ev, tr = res["evaluation"], res["training"]

    def runs_of(agent: str, have: dict) -> list[str]:
        """An agent's training runs that ``have`` holds (a baseline is its own one run)."""
        return [n for n in config.runs(agent) if n in have]

    def pair(a: str, b: str, cls: str, ratio: float = 1.0):
        return runs_interval([ev[n]["per_target"].get(cls) or {} for n in runs_of(a, ev)],
                             [ev[n]["per_target"].get(cls) or {} for n in runs_of(b, ev)], ratio)

    def at_most(limit: float, key: str) -> Interval | None:
        """PiPRL's LOS mean (over runs and targets) minus ``limit``, with its interval."""
        per_run = [ev[n][key].get("LOS") for n in runs_of("piprl", ev)]
        if not per_run or not all(per_run):
            return None
        if len(per_run) == 1:
            m = asdict(mean_interval(per_run[0]))
            return Interval(m["estimate"] - limit, m["low"] - limit, m["high"] - limit, m["n"])
        return runs_interval(per_run, [dict.fromkeys(per_run[0], limit)])

    for a, b, ratio, claim in (("piprl", "wan", 1.0, "PiPRL < WAN in 2+-NLOS (NPL difference)"),
                               ("wan", "nprl", 1.0, "WAN < NPRL in 2+-NLOS (NPL difference)"),
                               ("piprl", "nprl", 0.6, "PiPRL ≤ 0.6 × NPRL in 2+-NLOS (PiPRL − 0.6 · NPRL)")):
        if (d := pair(a, b, "2+-NLOS", ratio)) is not None:
            res["orderings"].append(ordering(claim, d))
    for abl in ("piprl-no-snr", "piprl-no-link-state"):
        if (d := pair("piprl", abl, "2+-NLOS")) is not None:
            res["orderings"].append(ordering(f"PiPRL < {abl} in 2+-NLOS (NPL difference)", d))
    if (d := at_most(1.15, "per_target")) is not None:
        res["orderings"].append(ordering("PiPRL's LOS NPL ≤ 1.15 (mean − 1.15)", d))
        if (d := at_most(1.05, "per_target_oracle")) is not None:
            res["orderings"].append(ordering("PiPRL's LOS NPL over the oracle's ≤ 1.05 (mean − 1.05)", d))
    cap = config.train.max_episodes
    episodes = [[_episodes_per_task(tr[n]["records"], cap) for n in runs_of(v, tr)] for v in ("piprl", "nprl")]
    if (d := runs_interval(*episodes, 0.5)) is not None:
        res["orderings"].append(ordering("PiPRL needs ≤ 0.5 × NPRL's episodes per task (PiPRL − 0.5 · NPRL)", d))
    return res


def _episodes_per_task(records: list[dict], cap: int) -> dict[str, float]:
    """Each finished task's own stage: episodes to the criterion, or ``cap`` when it was never met. A task a
    stopped run was inside (fewer episodes than the cap, criterion not met) is left out: its count is neither."""
    return {r["task"]: float(r["criterion_episodes"] if r.get("criterion_episodes") is not None else r["episodes"])
            for r in records if r["kind"] == "task" and (r.get("criterion_episodes") is not None
                                                         or r["episodes"] >= cap)}


# ------------------------------------------------------------------------------------------------- report
def write_report(res: dict, folder: Path) -> Path:
    """``report.md``, the figures and ``results.json`` into ``folder``, and the same as ``index.html`` with a page
    per test target."""
    from piprl.experiments import html_report, paper
    from piprl.experiments.html_report import target_section
    from piprl.navigation.tasks import select_map_tasks

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    figures = _figures(res, folder)
    cfg = res["config"]
    config = ReproduceConfig.from_dict(cfg)
    seeds = ("Each trained agent is one training run, so they leave out how much another training seed would move "
             "it." if config.seeds == 1 else
             f"Each trained agent is {config.seeds} training runs (seeds {config.seed}–"
             f"{config.seed + config.seeds - 1}, NAME_seedS for the later ones), evaluated on the same episodes; the "
             "orderings resample training runs, then targets.")
    lines = ["# Reproduction of the paper's experiment", "",
             f"Training: tasks {cfg['train']['tasks']}"
             + (f" of {cfg['train']['tasks_file']}" if cfg["train"].get("tasks_file") else "")
             + f", at most {cfg['train']['max_episodes']} episodes per task, "
             f"horizon {cfg['train']['horizon']}, fast mode, {cfg['train']['num_envs']} episodes side by side, seed "
             f"{cfg['seed']}. "
             f"Evaluation: maps {cfg['eval_maps']}, {cfg['repeats']} repeats per target, {cfg['eval_mode']} mode. "
             f"Simulator and radio settings: {_settings_text(cfg.get('sim'))}. "
             "Intervals are 95 % bootstrap intervals over targets (tasks, for episode counts). " + seeds, ""]
    runs = [r for r in res.get("log", []) if r.get("left")]  # the starts that had something to run
    if runs:
        lines += ["Run by: " + "; ".join(f"{r['code']} from {r['started']} (stages left at that start: "
                                         f"{', '.join(r['left'])})" for r in runs) + " (`log.jsonl`).", ""]
    if res["missing"]:
        lines += ["**Not complete yet** (run the same command again to continue): " + "; ".join(res["missing"]) + ".",
                  ""]
    # Table 1
    tr = res["training"]
    if tr:
        lines += ["## Table 1: training cost per map", "",
                  "Episodes to the criterion, averaged over the map's tasks (a task never solved counts its cap), "
                  "and CPU-hours of the map's own tasks (one core each; NPRL's rotation revisits in the last "
                  "row). Paper: GPU hours on a Threadripper 3990X with an RTX 8000."
                  + (" Each figure is the mean over the variant's finished training runs; the total gives their "
                     "range." if config.seeds > 1 else ""), ""]
        names = [v for v in ("piprl", "nprl") if v in tr]
        done = {n: [r for r in config.runs(n) if r in tr and tr[r]["stages_done"] == tr[r]["stages"]] for n in names}
        runs = {n: [tr[r]["records"] for r in (done[n] or [r for r in config.runs(n) if r in tr])] for n in names}
        head = "| map | " + " | ".join(f"{n} episodes | {n} CPU-h" for n in names) + \
               " | paper PiPRL episodes | paper NPRL episodes |"
        lines += [head, "|---|" + "---|---|" * len(names) + "---|---|"]
        maps = list(dict.fromkeys(r["task"][0] for n in names for r in tr[n]["records"] if r["kind"] == "task"))

        def tasks_of(records: list, m: str | None = None) -> list:
            return [r for r in records if r["kind"] == "task" and (m is None or r["task"][0] == m)]

        for m in maps:
            cells = []
            for n in names:
                per_run = [recs for rs in runs[n] if (recs := tasks_of(rs, m))]
                # a task a stopped run is inside has no count yet (_episodes_per_task), so a map may have none
                eps = [e for recs in per_run if (e := _episodes_per_task(recs, cfg["train"]["max_episodes"]))]
                cells += [f"{np.mean([np.mean(list(e.values())) for e in eps]):.0f}" if eps else "-",
                          f"{np.mean([sum(r['seconds'] for r in recs) for recs in per_run]) / 3600:.3g}"
                          if per_run else "-"]
            p = paper.TRAINING.get(m)
            lines.append(f"| {m} | " + " | ".join(cells) + (f" | {p[1]} | {p[3]} |" if p else " | - | - |"))
        tot = []
        for n in names:
            totals = [sum(_episodes_per_task(tasks_of(rs), cfg["train"]["max_episodes"]).values()) for rs in runs[n]]
            spread = f" ({min(totals):.0f}–{max(totals):.0f})" if len(totals) > 1 else ""
            tot += [f"{np.mean(totals):.0f} in all{spread}",
                    f"{np.mean([sum(r['seconds'] for r in tasks_of(rs)) for rs in runs[n]]) / 3600:.3g}"]
        lines.append("| all | " + " | ".join(tot) + " | | |")

        def rotation(rs: list, key: str) -> float:
            return sum(r[key] for r in rs if r["kind"] == "rotation")

        rot = [f"{np.mean([rotation(rs, 'episodes') for rs in runs[n]]):.0f} | "
               f"{np.mean([rotation(rs, 'seconds') for rs in runs[n]]) / 3600:.3g}" for n in names]
        lines += ["| rotation | " + " | ".join(rot) + " | | |", ""]
        for v, d in tr.items():
            lines.append(f"- {v}: {d['stages_done']}/{d['stages']} stages, "
                         f"{sum(r['seconds'] for r in d['records']) / 3600:.3g} CPU-hours in all")
        lines += ["", f"![Line charts: episodes to the criterion per training task, and cumulative CPU-hours, for each "
                      f"trained agent]({figures['training'].name})", ""]
    # Table 2
    ev = res["evaluation"]
    if ev:
        lines += ["## Table 2: NPL per test map and link-state class", "",
                  "Mean ± standard deviation over every episode (a failure counts the horizon); in brackets the "
                  "paper's mean.", ""]
        for name, d in ev.items():
            lines += [f"### {name}: {d['successes']}/{d['episodes']} episodes found the transmitter", "",
                      "| map | " + " | ".join(CLASSES) + " |", "|---|---|---|---|"]
            for m in sorted({r["map"] for r in d["summary"]}):
                cells = []
                for k, c in enumerate(CLASSES):
                    r = next((r for r in d["summary"] if r["map"] == m and r["class"] == c), None)
                    pp = paper.NPL.get(_variant_of(config, name) or name, {}).get(m)
                    cells.append((f"{r['npl_mean']:.2f} ± {r['npl_std']:.2f}" if r else "-")
                                 + (f" ({pp[k]:.2f})" if pp else ""))
                lines.append(f"| {m} | " + " | ".join(cells) + " |")
            lines.append("| all targets | " + " | ".join(
                str(_interval(d["class_mean"][c])) if c in d["class_mean"] else "-" for c in CLASSES) + " |")
            lines.append("| over the oracle | " + " | ".join(
                str(_interval(d["class_mean_oracle"][c])) if c in d["class_mean_oracle"] else "-"
                for c in CLASSES) + " |")
            lines.append("")
        lines += [f"![Bar chart: each agent's mean NPL per link-state class over the test targets, with 95 % "
                  f"intervals]({figures['npl'].name})", ""]
        # Table 3
        rows = [n for v in ("wan", "piprl", "piprl-no-snr", "piprl-no-link-state") for n in config.runs(v) if n in ev]
        if rows:
            lines += ["## Table 3: ablations, NPL over all test targets", "",
                      "| agent | " + " | ".join(CLASSES) + " | paper |", "|---|---|---|---|---|"]
            for n in rows:
                cm = ev[n]["class_mean"]
                lines.append(f"| {n} | " + " | ".join(str(_interval(cm[c])) if c in cm else "-" for c in CLASSES)
                             + " | " + " / ".join(f"{x:.2f}" for x in paper.ABLATION[_variant_of(config, n) or n])
                             + " |")
            lines.append("")
    if res["orderings"]:
        lines += ["## The orderings the paper's claims rest on", "",
                  "A claim *holds* when its whole interval lies below 0, *does not hold* when it lies above, and "
                  "is *not told apart* otherwise.", "", "| claim | estimate [95 % interval] | targets | verdict |",
                  "|---|---|---|---|"]
        for o in res["orderings"]:
            lines.append(f"| {o['claim']} | {o['estimate']:.2f} [{o['low']:.2f}, {o['high']:.2f}] | {o['n']} | "
                         f"{o['verdict']} |")
        lines.append("")
    pages: list = []
    if res["evaluation"]:
        more, pages = target_section("Every test target", select_map_tasks(config.eval_maps, _protocol_tasks(config)),
                                     res["evaluation"], config.repeats, folder.parent / "replays",
                                     replay_agent(config), config.seed)
        lines += more
    return html_report.write_report(folder, "Reproduction of the paper's experiment", lines, pages)


def _settings_text(sim: dict | None) -> str:
    """The settings that differ from the defaults, and the radio world they trace in if it is a bundled one
    (``sim``: the stored form, null for a run from before the wan world was the default)."""
    config = settings_as_run(sim, "the reproduction's settings")
    changed = changed_settings(config)
    world = radio_world_of(config.radio)
    text = ", ".join(f"`{c}`" for c in changed) if changed else "the defaults"
    return f"the radio world `{world}` (`--config {world}`): {text}" if world else text


def _interval(d: dict):
    from piprl.experiments.stats import Interval

    return Interval(**d)


def _figures(res: dict, folder: Path) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = {"training": folder / "training.png", "npl": folder / "npl.png"}
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 4.5))
    for v, d in res["training"].items():
        recs = [r for r in d["records"] if r["kind"] == "task"]
        eps = list(_episodes_per_task(recs, res["config"]["train"]["max_episodes"]).values())
        ax.plot(range(1, len(eps) + 1), eps, marker=".", lw=1, label=v)
        ax2.plot(range(1, len(recs) + 1), np.cumsum([r["seconds"] for r in recs]) / 3600, lw=1.5, label=v)
    ax.set_xlabel("task (A1 … O10, in training order)")
    ax.set_ylabel("episodes to the criterion")
    if any(line.get_ydata().size and min(line.get_ydata()) > 0 for line in ax.get_lines()):
        ax.set_yscale("log")
    ax2.set_xlabel("task")
    ax2.set_ylabel("CPU-hours, cumulative")
    for a in (ax, ax2):
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths["training"], dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    full = max((d["episodes"] for d in res["evaluation"].values()), default=0)
    class_bars(ax, res["evaluation"], {n: f"{n} ({d['episodes']} of {full} episodes)"
                                       for n, d in res["evaluation"].items() if d["episodes"] < full})
    ax.set_ylabel("NPL, mean over test targets (95 % interval)")
    fig.tight_layout()
    fig.savefig(paths["npl"], dpi=100)
    plt.close(fig)
    return paths
